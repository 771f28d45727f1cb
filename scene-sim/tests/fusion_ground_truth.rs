//! Fusion and proposals on scene-sim frames (exact ground truth).

use rgbd_fusion::fusion::{FusionRule, fuse_depth};
use rgbd_fusion::metrics::DepthErrorAccumulator;
use rgbd_fusion::proposals::{ProposalParams, box_iou, rgbd_proposals};
use rgbd_fusion::{ReprojectOptions, reproject_depth};
use scene_sim::render::{Rig, fusion_sources, render, sample_view};
use scene_sim::scene::{Scene, SceneKind};
use scene_sim::sensor::SensorParams;

#[test]
fn artifact_aware_fusion_beats_each_unit_and_covers_more() {
    let rig = Rig::dual_sr300(SensorParams::default());
    let su = &rig.units[0];
    let band = rig.wall_artifact_weights(0, 0.05);
    // Errors on pixels both fused and unit have: (fused, unit) sums.
    let mut vs = [(0.0f64, 0.0f64); 2];
    let mut cov =
        [DepthErrorAccumulator::default(), DepthErrorAccumulator::default(), DepthErrorAccumulator::default()];
    for k in 0..6 {
        let scene = Scene::generate(SceneKind::Shelf, 500 + k);
        let frame = render(&scene, &rig, &sample_view(&scene, k), k);
        let sources = fusion_sources(&rig, &frame, &[Some(&band), Some(&band)]);
        let (up, upper, lower) = (&frame.units[0], sources[0], sources[1]);
        let fused = fuse_depth(&[upper, lower], &su.color, &FusionRule::paper()).unwrap();
        let singles = [upper, lower].map(|s| {
            reproject_depth(s.depth, s.intrinsics, &su.color, &s.reference_from_source, &ReprojectOptions::default())
                .unwrap()
        });
        let gt = &up.depth_exact_color;
        for (u, single) in singles.iter().enumerate() {
            for i in 0..gt.as_slice().len() {
                let (g, f, s) = (gt.as_slice()[i], fused.depth.as_slice()[i], single.as_slice()[i]);
                if g > 0.0 && f > 0.0 && s > 0.0 {
                    vs[u].0 += (f - g).abs() as f64;
                    vs[u].1 += (s - g).abs() as f64;
                }
            }
            cov[u].add(single, gt).unwrap();
        }
        cov[2].add(&fused.depth, gt).unwrap();
        assert!(fused.weight.iter().zip(fused.depth.as_slice()).all(|(w, d)| (*d > 0.0) == (*w > 0.0) && *w <= 1.0));
    }
    for (u, (f, s)) in vs.iter().enumerate() {
        assert!(f < s, "unit {u}: fused error {f} not below the unit's {s}");
    }
    let c: Vec<f64> = cov.into_iter().map(|a| a.finish().coverage).collect();
    assert!(c[2] > c[0] && c[2] > c[1], "coverage {c:?}");
}

#[test]
fn proposals_recall_ground_truth_objects() {
    let rig = Rig::dual_sr300(SensorParams::ideal());
    let (mut found, mut total) = (0, 0);
    for k in 0..10 {
        let scene = Scene::generate(SceneKind::Shelf, 1000 + k);
        let frame = render(&scene, &rig, &sample_view(&scene, 1 + k), k);
        let u = &frame.units[0];
        let props =
            rgbd_proposals(&u.color, &u.depth_exact_color, &rig.units[0].color, &ProposalParams::default()).unwrap();
        assert!(props.len() <= 1000);
        for t in u.objects.iter().filter(|t| t.visible_fraction >= 0.3) {
            let Some(b) = t.visible_box else { continue };
            total += 1;
            found += props.iter().any(|p| box_iou(p.bbox, b) >= 0.5) as usize;
        }
    }
    let recall = found as f64 / total as f64;
    assert!(total >= 20 && recall >= 0.6, "recall {recall} over {total}");
}
