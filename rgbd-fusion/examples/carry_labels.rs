//! Carries the labels of some frames of an APC 2016 toolbox scene into the
//! others and scores them against those frames' own labels: IoU per object
//! with the recorded poses or ICP-refined ones, with or without edge
//! snapping, and over the pixels some labelled frame saw.
//!
//! ```sh
//! cargo run --release -p rgbd-fusion --example carry_labels -- \
//!     --scene ../shared/data/apc2016-shelf-bin-b --from 0-4 --to 5-9
//! ```

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Parser;
use nalgebra::Isometry3;
use rgbd_fusion::carry::{CarriedLabels, CarryParams, SnapParams, SourceView, carry_labels, snap_to_edges};
use rgbd_fusion::datasets::apc::ApcScene;
use rgbd_fusion::icp::{IcpFrame, IcpParams, align_frames};
use rgbd_fusion::{CameraIntrinsics, ClassMap, DepthImage, ReprojectOptions, RgbImage, reproject_depth, viz};

#[derive(Parser)]
#[command(about = "Carry labels between the frames of an APC toolbox scene and score them")]
struct Args {
    /// Scene folder (cam.info.txt with camera poses, frames, segm/).
    #[arg(long)]
    scene: PathBuf,
    /// Labelled frames, e.g. `0-4` or `0,2,4`.
    #[arg(long, default_value = "0-4")]
    from: String,
    /// Frames to carry into (their own labels are only used for scoring).
    #[arg(long, default_value = "5-9")]
    to: String,
    /// Use the toolbox's registered depth instead of reprojecting the raw
    /// depth (`raw/`) with crack filling, which leaves fewer holes.
    #[arg(long)]
    registered_depth: bool,
    /// ICP: distance gate of the first iteration, m.
    #[arg(long, default_value_t = IcpParams::default().max_distance_m)]
    icp_max_distance: f64,
    /// ICP: smallest distance gate, m.
    #[arg(long, default_value_t = IcpParams::default().min_distance_m)]
    icp_min_distance: f64,
    /// ICP: largest angle between paired normals, degrees.
    #[arg(long, default_value_t = IcpParams::default().max_normal_angle_rad.to_degrees())]
    icp_normal_angle_deg: f64,
    /// Write the carried labels of each target frame as PNG overlays here.
    #[arg(long)]
    save_png: Option<PathBuf>,
}

/// `0-4`, `0,2,4` or `1-3,7`.
fn frames(text: &str) -> anyhow::Result<Vec<usize>> {
    let mut out = Vec::new();
    for part in text.split(',') {
        match part.split_once('-') {
            Some((a, b)) => out.extend(a.trim().parse::<usize>()?..=b.trim().parse::<usize>()?),
            None => out.push(part.trim().parse()?),
        }
    }
    Ok(out)
}

struct Frame {
    color: RgbImage,
    depth: DepthImage,
    labels: ClassMap,
    cam: CameraIntrinsics,
    world_from_camera: Isometry3<f64>,
}

fn load(scene: &ApcScene, i: usize, registered: bool) -> anyhow::Result<Frame> {
    let color = scene.color(i)?;
    let labels = scene.class_labels(i, 42)?;
    let cam = scene.color_intrinsics(color.width(), color.height())?;
    let depth = if registered {
        scene.registered_depth(i)?
    } else {
        let raw = scene.raw_depth(i)?;
        let depth_cam = scene.depth_intrinsics(raw.width(), raw.height())?;
        reproject_depth(&raw, &depth_cam, &cam, &scene.info().color_from_depth, &ReprojectOptions::default())?
    };
    let name = &scene.frames()[i];
    let world_from_camera =
        *scene.info().camera_pose(name).with_context(|| format!("cam.info.txt has no camera pose for {name}"))?;
    Ok(Frame { color, depth, labels, cam, world_from_camera })
}

/// Per class: intersection and union, over all pixels and over seen ones;
/// ground-truth pixels and the seen ones among them.
#[derive(Default, Clone, Copy)]
struct Tally {
    inter: usize,
    union: usize,
    seen_inter: usize,
    seen_union: usize,
    truth: usize,
    truth_seen: usize,
}

fn score(tallies: &mut [Tally], predicted: &ClassMap, truth: &ClassMap, carried: &CarriedLabels) {
    for (k, t) in tallies.iter_mut().enumerate().skip(1) {
        let k = k as u16;
        for ((&p, &g), &s) in predicted.as_slice().iter().zip(truth.as_slice()).zip(&carried.seen) {
            let (p, g) = (p == k, g == k);
            t.inter += usize::from(p && g);
            t.union += usize::from(p || g);
            t.truth += usize::from(g);
            if s {
                t.seen_inter += usize::from(p && g);
                t.seen_union += usize::from(p || g);
                t.truth_seen += usize::from(g);
            }
        }
    }
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let scene = ApcScene::open(&args.scene)?;
    let (from, to) = (frames(&args.from)?, frames(&args.to)?);
    if from.is_empty() || to.is_empty() {
        bail!("--from and --to must name frames");
    }
    let load_all =
        |ids: &[usize]| ids.iter().map(|&i| load(&scene, i, args.registered_depth)).collect::<anyhow::Result<Vec<_>>>();
    let (sources, targets) = (load_all(&from)?, load_all(&to)?);
    let classes: Vec<u16> = {
        let mut c: Vec<u16> = targets.iter().flat_map(|f| f.labels.as_slice().iter().copied()).collect();
        c.sort_unstable();
        c.dedup();
        c.into_iter().filter(|&k| k > 0).collect()
    };
    let n_classes = 1 + classes.iter().copied().max().unwrap_or(0) as usize;
    let icp = IcpParams {
        max_distance_m: args.icp_max_distance,
        min_distance_m: args.icp_min_distance,
        max_normal_angle_rad: args.icp_normal_angle_deg.to_radians(),
        ..IcpParams::default()
    };
    let source_frames: Vec<IcpFrame> =
        sources.iter().map(|f| IcpFrame::new(&f.depth, &f.cam, icp.normal_radius)).collect::<Result<_, _>>()?;
    let modes = ["recorded poses", "recorded + snap", "ICP", "ICP + snap"];
    let mut tallies = vec![vec![Tally::default(); n_classes]; modes.len()];
    let mut ms = Vec::new();
    let mut kept_initial = Vec::new();
    for (ti, t) in targets.iter().enumerate() {
        let start = Instant::now();
        let target_frame = IcpFrame::new(&t.depth, &t.cam, icp.normal_radius)?;
        let recorded: Vec<Isometry3<f64>> =
            sources.iter().map(|s| t.world_from_camera.inverse() * s.world_from_camera).collect();
        let mut refined = Vec::new();
        for (s, init) in source_frames.iter().zip(&recorded) {
            let fit = align_frames(s, &target_frame, init, &icp)?;
            kept_initial.push(fit.kept_initial);
            refined.push(fit.target_from_source);
        }
        let views = |poses: &[Isometry3<f64>]| -> Vec<SourceView<'_>> {
            sources
                .iter()
                .zip(poses)
                .map(|(s, p)| SourceView { labels: &s.labels, depth: &s.depth, cam: &s.cam, target_from_source: *p })
                .collect()
        };
        let carried_icp = carry_labels(&views(&refined), &t.depth, &t.cam, &CarryParams::default())?;
        let snapped_icp = snap_to_edges(&carried_icp, &t.color, &t.depth, &SnapParams::default())?;
        ms.push(start.elapsed().as_secs_f64() * 1e3);
        let carried_rec = carry_labels(&views(&recorded), &t.depth, &t.cam, &CarryParams::default())?;
        let snapped_rec = snap_to_edges(&carried_rec, &t.color, &t.depth, &SnapParams::default())?;
        for (m, (pred, carried)) in [
            (&carried_rec.labels, &carried_rec),
            (&snapped_rec, &carried_rec),
            (&carried_icp.labels, &carried_icp),
            (&snapped_icp, &carried_icp),
        ]
        .into_iter()
        .enumerate()
        {
            score(&mut tallies[m], pred, &t.labels, carried);
        }
        if let Some(dir) = &args.save_png {
            std::fs::create_dir_all(dir)?;
            let out = viz::overlay_labels(&t.color, &snapped_icp);
            rgbd_fusion::io::write_rgb_png(dir.join(format!("carried-{}.png", to[ti])), &out)?;
        }
    }
    println!("| mode | {} | mean |", classes.iter().map(|k| format!("class {k}")).collect::<Vec<_>>().join(" | "));
    println!("|---|{}---|", "---|".repeat(classes.len()));
    for (m, mode) in modes.iter().enumerate() {
        let iou = |f: fn(&Tally) -> (usize, usize)| -> Vec<f64> {
            classes.iter().map(|&k| f(&tallies[m][k as usize])).map(|(i, u)| i as f64 / u.max(1) as f64).collect()
        };
        for (what, v) in [("all", iou(|t| (t.inter, t.union))), ("seen", iou(|t| (t.seen_inter, t.seen_union)))] {
            let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
            let cells: Vec<String> = v.iter().map(|x| format!("{x:.3}")).collect();
            println!("| {mode}, {what} pixels | {} | {mean:.3} |", cells.join(" | "));
        }
    }
    let seen: Vec<String> = classes
        .iter()
        .map(|&k| {
            let t = &tallies[2][k as usize];
            format!("{:.2}", t.truth_seen as f64 / t.truth.max(1) as f64)
        })
        .collect();
    println!("| seen share of the object's pixels (ICP) | {} | |", seen.join(" | "));
    let kept = kept_initial.iter().filter(|&&k| k).count();
    println!("ICP kept the recorded pose for {kept} of {} frame pairs", kept_initial.len());
    ms.sort_by(f64::total_cmp);
    println!("ms per carried frame (ICP × {} + carry + snap): median {:.0}", sources.len(), ms[ms.len() / 2]);
    Ok(())
}
