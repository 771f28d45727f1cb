//! The `clutter` command-line tool.

mod demo;
mod malloc;
mod pick;
mod train;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use crate::pick::{PickArgs, RunArgs};
use crate::train::{EvalArgs, TrainArgs};

#[derive(Parser)]
#[command(name = "clutter", version, about = "RGB-D perception and suction grasping in clutter")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// How folds keep frames together.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum Groups {
    /// Each scene's frames in one fold.
    Scene,
    /// Frames one by one.
    Frame,
}

impl From<Groups> for clutter_pipeline::dataset::FoldGrouping {
    fn from(g: Groups) -> Self {
        match g {
            Groups::Scene => Self::Scene,
            Groups::Frame => Self::Frame,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Run the whole picking system on a fresh machine and write a report:
    /// synthetic shelf data, both nets trained (cached for the next run),
    /// the paper's figures, picks in synthetic scenes and in the real APC
    /// bin, `OUT/report.html` + `OUT/summary.json`.
    Demo {
        /// Report folder (also caches the data and the trained models).
        #[arg(long, default_value = "clutter-demo")]
        out: PathBuf,
        /// The longer plan (more data and epochs, ≈ 15 min of training).
        #[arg(long)]
        full: bool,
        /// EfficientNet-Lite0 weights (default: the cache; fetched when missing).
        #[arg(long)]
        weights: Option<PathBuf>,
        /// Also write `OUT/recording.rrd`: every pick's stages for the rerun
        /// viewer (a build with `--features rerun`).
        #[arg(long)]
        rrd: bool,
        /// Print the summary as one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Train the detector and the segmenter of a setup on a labelled
    /// toolbox-layout folder (real or scene-sim) and write a model folder.
    Train(TrainArgs),
    /// Pick one object in a recorded frame: perception, suction grasp, UR10 motion.
    Pick(PickArgs),
    /// Run a setup's perception over every frame of a recording: label
    /// images, overlays, detections (and the figures when it has labels).
    Run(RunArgs),
    /// The paper's runtime table on this machine: training and test time per module.
    Bench {
        /// Training epochs per net for the timing (on the real bin's frames 0–6).
        #[arg(long, default_value_t = 2)]
        epochs: usize,
        /// Simulated frames for the stereo and fusion timings.
        #[arg(long, default_value_t = 2)]
        synthetic_frames: usize,
        /// EfficientNet-Lite0 weights.
        #[arg(long)]
        weights: Option<PathBuf>,
        /// `picking`, `picking-accurate` or a setup JSON file that plans grasps.
        #[arg(long, default_value = "picking")]
        setup: String,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Cross-validate both nets on iterative stratified folds and print the
    /// paper's tables (detection mAP, localisation F1, pixel F1, per object).
    Eval(EvalArgs),
    /// Split a data set into folds by iterative stratification (Sechidis et
    /// al. 2011; each frame's label set = the objects in it).
    Split {
        /// A toolbox-layout folder or a scene-sim data set root.
        #[arg(long)]
        data: PathBuf,
        /// Number of folds.
        #[arg(long, default_value_t = 5)]
        folds: usize,
        /// Seed of the tie-breaking.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Keep each scene's frames (a scene-sim scene, a recording folder)
        /// in one fold, as `clutter eval` does on a set of several scenes.
        #[arg(long, value_enum, default_value = "frame")]
        groups: Groups,
        /// Print `{"folds", "label_counts", "frame_labels", "frames"}` as one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Print a setup as JSON, checked: a shipped one by name (`picking`,
    /// `picking-accurate`, `disaster`) as the start of your own setup file,
    /// or your file as `train`, `pick` and `run` will read it.
    Setup {
        /// A shipped setup's name or a setup JSON file.
        name: String,
    },
    /// Label the frames of a toolbox-layout folder in the browser: a local
    /// web app (polygon, brush, eraser, RGB-D segments, labels carried from
    /// labelled views); prints `annotate: URL` first and serves until
    /// stopped.
    Annotate {
        /// The toolbox-layout folder (cam.info.txt, frames, segm/).
        #[arg(long)]
        data: PathBuf,
        /// Port (0 = any free one).
        #[arg(long, default_value_t = 8765)]
        port: u16,
        /// Interface to listen on; anything but loopback is warned about.
        #[arg(long, default_value = "127.0.0.1")]
        host: std::net::IpAddr,
        /// Class list, one name per line (default: the 39 APC 2016 classes).
        #[arg(long)]
        classes: Option<PathBuf>,
    },
}

fn main() -> std::process::ExitCode {
    malloc::keep_freed_memory();
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("clutter: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Train(a) => train::train(a)?,
        Command::Eval(a) => train::eval(a)?,
        Command::Pick(a) => pick::pick(a)?,
        Command::Split { data, folds, seed, groups, json } => demo::split(&data, folds, seed, groups, json)?,
        Command::Annotate { data, port, host, classes } => {
            clutter_pipeline::annotate::serve(&clutter_pipeline::annotate::AnnotateOptions {
                data,
                host,
                port,
                classes,
            })?
        }
        Command::Run(a) => pick::run_cmd(a)?,
        Command::Setup { name } => {
            println!("{}", serde_json::to_string_pretty(&clutter_pipeline::setup::Setup::named(&name)?)?);
        }
        Command::Bench { epochs, synthetic_frames, weights, setup, json } => {
            let setup = clutter_pipeline::setup::Setup::named(&setup)?;
            let weights = weights.unwrap_or_else(clutter_pipeline::models::default_weights);
            let work = std::env::temp_dir().join(format!("clutter-bench-{}", std::process::id()));
            let real = clutter_pipeline::shared_data_dir().join(clutter_pipeline::demo::REAL_BIN);
            let r = clutter_pipeline::bench::bench(&setup, &real, &work, &weights, epochs, synthetic_frames);
            std::fs::remove_dir_all(&work).ok();
            let r = r?;
            if json {
                println!("{}", serde_json::to_string(&r)?);
            } else {
                print!("{}", r.markdown());
            }
        }
        Command::Demo { out, full, weights, rrd, json } => demo::demo(out, full, weights, rrd, json)?,
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use clap::{CommandFactory as _, Parser as _};

    use super::{Cli, Command};

    #[test]
    fn the_command_line_is_well_formed_and_fills_its_defaults() {
        Cli::command().debug_assert();
        let cli = Cli::try_parse_from(["clutter", "train", "--data", "d", "--out", "m", "--frames", "0-6"]).unwrap();
        let Command::Train(a) = cli.command else { panic!("not train") };
        assert_eq!(
            (a.setup.as_str(), a.frames.as_deref(), a.training.seed, a.training.no_flips),
            ("picking", Some("0-6"), 1, false)
        );
        let cli = Cli::try_parse_from(["clutter", "run", "--scene", "s", "--model", "m", "--out", "o"]).unwrap();
        let Command::Run(a) = cli.command else { panic!("not run") };
        assert_eq!((a.setup.as_str(), a.rrd), ("disaster", false));
        let cli = Cli::try_parse_from(["clutter", "setup", "picking-accurate"]).unwrap();
        assert!(matches!(cli.command, Command::Setup { name } if name == "picking-accurate"));
        let e = Cli::try_parse_from(["clutter", "pick", "--scene", "s", "--frame", "x"]).err().unwrap();
        assert_eq!(e.kind(), clap::error::ErrorKind::ValueValidation, "{e}");
    }
}
