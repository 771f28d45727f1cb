//! Tests of training, the shared feature cache and loading.

use burn::module::Module;

use super::*;

/// Every float parameter of `m`, in visiting order.
fn parameters(m: &impl Module) -> Vec<f32> {
    struct Collect(Vec<f32>);
    impl burn::module::ModuleVisitor for Collect {
        fn visit_float<const D: usize>(&mut self, p: &burn::module::Param<burn::tensor::Tensor<D>>) {
            self.0.extend(p.val().into_data().iter::<f32>());
        }
    }
    let mut c = Collect(Vec::new());
    m.visit(&mut c);
    c.0
}

/// The files under `dir` (relative paths), but the weight records
/// (compared by value: they hold random parameter ids).
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_path_buf();
                if rel.extension().is_some_and(|e| e == "json") && rel.as_os_str() != MANIFEST_FILE {
                    // Configs: equal bytes.
                    out.push(rel.with_extension(format!("json:{}", std::fs::read_to_string(&p).unwrap())));
                } else {
                    out.push(rel);
                }
            }
        }
    }
    out.sort();
    out
}

#[test]
fn nets_trained_on_part_of_shared_features_equal_nets_trained_on_those_frames_alone() {
    let weights = default_weights();
    let bin = crate::shared_data_dir().join("apc2016-shelf-bin-b");
    if !(weights.is_file() && bin.is_dir()) {
        assert!(std::env::var_os("CI").is_none(), "missing under CI: {} or {}", weights.display(), bin.display());
        eprintln!("SKIPPED: {} or {} missing", weights.display(), bin.display());
        return;
    }
    let setup = Setup::named("picking").unwrap();
    let set = DataSet::open(&bin).unwrap();
    let opts =
        TrainOptions { detector_epochs: 1, segmenter_epochs: 1, seed: 3, flips: false, weights, checkpoints: false };
    let tmp = std::env::temp_dir().join(format!("clutter-shared-features-{}", std::process::id()));
    let (alone, shared) = (tmp.join("alone"), tmp.join("shared"));
    let m_alone = train_models(&setup, &set, &[4, 2], &opts, &alone, |_, _, _| {}).unwrap();
    // Frames 1–4 cached once; the nets trained on the cache's frames 4 and 2 (positions 3 and 1).
    let set_frames = [1, 2, 3, 4];
    let loaded = load_frames(&setup, &set, &set_frames, 0, |_, _| {}).unwrap();
    let features = SharedFeatures::compute(&setup, &loaded, &set_frames, &opts, |_, _, _| {}).unwrap();
    let m_shared = features.train(&setup, &set, &[3, 1], &opts, &shared, |_, _, _| {}).unwrap();

    assert_eq!(m_shared.trained_on, m_alone.trained_on);
    assert!(m_shared.trained_on[0].ends_with("frame-000004"), "{:?}", m_shared.trained_on);
    assert_eq!(m_shared.times_s.detector_features, 0.0);
    assert_eq!(files(&alone), files(&shared));
    let device = Device::default();
    let det = |dir: &Path| {
        let d = densecap_net::DenseCap::load(dir.join("detector"), None, &device).unwrap();
        parameters(&d.heads)
    };
    let seg = |dir: &Path| parameters(&seg_net::SegNet::load(dir.join("segmenter"), None, &device).unwrap().head);
    let (da, ds) = (det(&alone), det(&shared));
    assert!(da.len() > 1_000_000, "{} detector weights", da.len());
    assert!(da == ds, "the detectors differ");
    assert!(seg(&alone) == seg(&shared), "the segmenters differ");
    // Refinement passes, box voting and test-time flip are test-time only: the loading setup's choice wins.
    let mut run = setup.clone();
    (run.detector.refine_passes, run.detector.box_voting, run.detector.flip_test) = (2, true, true);
    run.segmenter.flip_test = true;
    let seg_flip = |s: Option<&Setup>| Models::load(&alone, s, &opts.weights).unwrap().segmenter.flip_test();
    assert_eq!((seg_flip(None), seg_flip(Some(&setup)), seg_flip(Some(&run))), (false, false, true));
    let inference = |s: Option<&Setup>| {
        let i = Models::load(&alone, s, &opts.weights).unwrap().detector.config.inference;
        (i.refine_passes, i.box_voting, i.flip_test)
    };
    assert_eq!(inference(None), (1, false, false));
    assert_eq!(inference(Some(&setup)), (1, false, false));
    assert_eq!(inference(Some(&run)), (2, true, true));
    let e = features.train(&setup, &set, &[0, 4], &opts, &shared, |_, _, _| {}).unwrap_err();
    assert!(format!("{e:#}").contains("frame 4 of 4 loaded"), "{e:#}");
    std::fs::remove_dir_all(&tmp).ok();
}

/// A model folder in `dir` holding only a manifest for `setup` (enough for
/// `Models::load`'s setup check, which runs before any weights are read).
fn write_manifest_only(dir: &Path, setup: Setup) {
    let manifest = ModelManifest {
        format: MODEL_FORMAT,
        setup,
        trained_on: vec![],
        detector_epochs: 1,
        segmenter_epochs: 1,
        times_s: TrainTimes::default(),
    };
    std::fs::write(dir.join(MANIFEST_FILE), serde_json::to_string(&manifest).unwrap()).unwrap();
}

#[test]
fn a_model_for_another_segmenter_input_size_or_context_is_refused_by_name() {
    let picking = Setup::named("picking").unwrap();
    let dir = std::env::temp_dir().join(format!("clutter-model-side-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut larger = picking.clone();
    larger.segmenter.max_side_px = Some(1080);
    let mut context = picking.clone();
    context.segmenter.context = Some(picking.seg_config().context + 8);
    for (trained, what) in [(larger, "segmenter input size"), (context, "segmenter context")] {
        write_manifest_only(&dir, trained);
        let e = format!("{:#}", Models::load(&dir, Some(&picking), Path::new("/nonexistent")).unwrap_err());
        assert!(e.contains(what) && !e.contains("class list"), "{e}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_model_of_the_picking_setup_is_refused_under_its_accurate_variant() {
    let (picking, accurate) = (Setup::named("picking").unwrap(), Setup::named("picking-accurate").unwrap());
    let dir = std::env::temp_dir().join(format!("clutter-model-accurate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    write_manifest_only(&dir, picking);
    let e = format!("{:#}", Models::load(&dir, Some(&accurate), Path::new("/nonexistent")).unwrap_err());
    for what in ["detector fine-tuned blocks", "detector feature stride", "segmenter fine-tuned blocks"] {
        assert!(e.contains(what), "{e}");
    }
    assert!(!e.contains("class list") && e.contains("picking-accurate"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
