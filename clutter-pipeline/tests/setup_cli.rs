//! `clutter setup`: a shipped setup's JSON is a setup file that reads back
//! as the same setup; an unknown name is one error line.

use std::process::Command;

fn clutter(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_clutter")).args(args).output().unwrap()
}

#[test]
fn a_printed_setup_reads_back_as_itself() {
    let dir = std::env::temp_dir().join(format!("clutter-setup-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut printed = std::collections::BTreeMap::new();
    for name in clutter_pipeline::setup::SHIPPED_SETUPS {
        let out = clutter(&["setup", name]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let file = dir.join(format!("{name}.json"));
        std::fs::write(&file, &out.stdout).unwrap();
        let shipped = clutter_pipeline::setup::Setup::named(name).unwrap();
        assert_eq!(clutter_pipeline::setup::Setup::from_file(&file).unwrap(), shipped, "{name}");
        let again = clutter(&["setup", file.to_str().unwrap()]);
        assert_eq!(again.stdout, out.stdout, "{name}");
        printed.insert(name, out.stdout);
    }
    let accurate: serde_json::Value = serde_json::from_slice(&printed["picking-accurate"]).unwrap();
    assert_eq!(
        (accurate["detector"]["feature_stride"].as_u64(), accurate["detector"]["tuned_blocks"].as_u64()),
        (Some(8), Some(5))
    );

    let bad = clutter(&["setup", "kitchen"]);
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && bad.stdout.is_empty());
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("clutter: error: unknown setup \"kitchen\""), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
