//! The segmenter end to end on synthetic frames: a tiny overfit case,
//! model directories, checkpoints and bad input. The faithful front
//! (random, seeded) needs no weight file; one test uses the real
//! EfficientNet-Lite0 weights when `scripts/fetch-weights.sh` has run.

use burn::tensor::Device;
use rgbd_fusion::{CameraIntrinsics, ClassMap, DepthImage, RgbImage};
use seg_net::metrics::PixelEvaluator;
use seg_net::train::train;
use seg_net::{
    DepthInput, FeatureCache, FrozenFront, SegError, SegNet, SegNetConfig, Segmenter, TrainConfig, encode_depth,
};

const W: u32 = 64;
const H: u32 = 48;

/// A grey textured background with a red square (class 1) on a raised
/// block and a blue disc (class 2) farther back; mirrored with `flip`.
fn scene(shift: i64) -> (RgbImage, DepthImage, ClassMap) {
    let mut rgb = RgbImage::new_black(W, H);
    let mut labels = vec![0u16; (W * H) as usize];
    let mut depth = vec![1.0f32; (W * H) as usize];
    for y in 0..H as i64 {
        for x in 0..W as i64 {
            let i = (y * W as i64 + x) as usize;
            let noise = ((x * 37 + y * 91) % 23) as u8;
            let mut px = [100 + noise, 100 + noise, 100 + noise];
            if (8 + shift..26 + shift).contains(&x) && (10..28).contains(&y) {
                px = [200, 40 + noise, 30];
                labels[i] = 1;
                depth[i] = 0.8;
            }
            let (dx, dy) = (x - 46 + shift, y - 30);
            if dx * dx + dy * dy < 81 {
                px = [30, 50 + noise, 210];
                labels[i] = 2;
                depth[i] = 0.9;
            }
            rgb.put_pixel(x as u32, y as u32, px);
        }
    }
    (rgb, DepthImage::from_vec(W, H, depth).unwrap(), ClassMap::new(W, H, labels).unwrap())
}

fn cam() -> CameraIntrinsics {
    CameraIntrinsics::new(60.0, 60.0, 31.5, 23.5, W, H).unwrap()
}

fn tiny_config() -> SegNetConfig {
    let mut c = SegNetConfig::faithful(vec!["square".into(), "disc".into()]);
    c.depth = DepthInput::RawDepth { min_m: 0.5, max_m: 1.5 };
    c.head.kernel = 5;
    c.head.dropout = [0.0, 0.0];
    c
}

fn tiny_cache(front: &FrozenFront, config: &SegNetConfig, shifts: &[i64]) -> FeatureCache {
    let mut cache = FeatureCache::new(config.planes(), 1);
    for &s in shifts {
        let (rgb, depth, labels) = scene(s);
        let d = encode_depth(config.depth, &depth, &cam()).unwrap();
        cache.add(front, &rgb, d.as_ref(), &labels, true).unwrap();
    }
    cache
}

#[test]
fn tiny_case_overfits_and_segments_the_held_out_shift() {
    let config = tiny_config();
    let device = Device::default();
    let front = FrozenFront::load(&config, "unused".as_ref(), &device).unwrap();
    let cache = tiny_cache(&front, &config, &[0, 4]);
    let mut net = SegNet::new(config.clone(), &device.clone().autodiff()).unwrap();
    let tc = TrainConfig::paper(60);
    let report = train(&mut net, &cache, &tc, None, |_| {}).unwrap();
    assert!(report.epoch_loss.last().unwrap() < &(report.epoch_loss[0] * 0.5), "{:?}", report.epoch_loss);
    let seg = Segmenter::new(front, &net).unwrap();
    let (rgb, depth, truth) = scene(2);
    let d = encode_depth(config.depth, &depth, &cam()).unwrap();
    let scores = seg.segment(&rgb, d.as_ref()).unwrap();
    assert_eq!((scores.width(), scores.height(), scores.planes()), (W, H, 3));
    let mut eval = PixelEvaluator::default();
    eval.add(&scores.labels(None).unwrap(), &truth).unwrap();
    let m = eval.finish();
    assert!(m.mean_f1 > 0.85, "{m:?}");
}

/// burn's random stream is one per process: each epoch holds it, so a
/// training beside others (their dropout drawing all the while) gives the
/// losses it gives alone.
#[test]
fn a_training_beside_others_gives_what_it_gives_alone() {
    let mut config = tiny_config();
    config.head.dropout = [0.5, 0.5];
    let device = Device::default();
    let front = FrozenFront::load(&config, "unused".as_ref(), &device).unwrap();
    let cache = tiny_cache(&front, &config, &[0, 4]);
    let run = |seed: u64| {
        let mut net = SegNet::new_seeded(config.clone(), seed, &device.clone().autodiff()).unwrap();
        let tc = TrainConfig { seed, ..TrainConfig::paper(6) };
        train(&mut net, &cache, &tc, None, |_| {}).unwrap().epoch_loss
    };
    let run = &run;
    let alone = run(1);
    let beside = std::thread::scope(|s| {
        let others: Vec<_> = (2..4).map(|seed| s.spawn(move || run(seed))).collect();
        let mine = run(1);
        for other in others {
            assert_ne!(other.join().unwrap(), alone, "another seed trained alike");
        }
        mine
    });
    assert_eq!(beside, alone);
}

#[test]
fn model_directories_round_trip_and_refuse_mismatches() {
    let config = tiny_config();
    let device = Device::default();
    let front = FrozenFront::load(&config, "unused".as_ref(), &device).unwrap();
    let net = SegNet::new(config.clone(), &device).unwrap();
    let dir = std::env::temp_dir().join(format!("seg-net-model-{}", std::process::id()));
    net.save(&dir).unwrap();
    // That loading draws no random values is `tests/lazy_load.rs`.
    let loaded = SegNet::load(&dir, Some(&config), &device).unwrap();
    let (rgb, depth, _) = scene(0);
    let d = encode_depth(config.depth, &depth, &cam()).unwrap();
    let f = front.extract(&rgb, d.as_ref(), false).unwrap();
    assert_eq!(net.segment(&f).unwrap(), loaded.segment(&f).unwrap());

    let mut other = config.clone();
    other.classes.push("third".into());
    let e = SegNet::load(&dir, Some(&other), &device).unwrap_err();
    assert!(matches!(&e, SegError::ModelMismatch { message, .. } if message.contains("class list")), "{e}");
    // Weights of another shape than the config says.
    let mut wider = config.clone();
    wider.head.hidden = [32, 16];
    let cfg = serde_json::to_string(&wider).unwrap();
    std::fs::write(dir.join("config.json"), cfg).unwrap();
    assert!(matches!(SegNet::load(&dir, None, &device), Err(SegError::ModelMismatch { .. })));
    // Features of another front.
    let rgb_only = SegNet::new(SegNetConfig { depth: DepthInput::None, ..config }, &device).unwrap();
    assert!(matches!(rgb_only.segment(&f), Err(SegError::ModelMismatch { .. })));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_input_is_a_typed_error() {
    let config = tiny_config();
    let device = Device::default();
    let front = FrozenFront::load(&config, "unused".as_ref(), &device).unwrap();
    let (rgb, depth, labels) = scene(0);
    let small = RgbImage::new_black(W / 2, H);
    assert!(matches!(front.extract(&rgb, Some(&small), false), Err(SegError::InvalidInput(_))));
    assert!(matches!(front.extract(&rgb, None, false), Err(SegError::InvalidInput(_))));
    let d = encode_depth(config.depth, &depth, &cam()).unwrap();
    let mut cache = FeatureCache::new(config.planes(), 1);
    let wrong = ClassMap::new(W, H, vec![3; (W * H) as usize]).unwrap();
    assert!(matches!(cache.add(&front, &rgb, d.as_ref(), &wrong, false), Err(SegError::InvalidInput(_))));
    let cropped = ClassMap::background(W, H - 1);
    assert!(matches!(cache.add(&front, &rgb, d.as_ref(), &cropped, false), Err(SegError::InvalidInput(_))));
    cache.add(&front, &rgb, d.as_ref(), &labels, false).unwrap();
    let mut net = SegNet::new(config, &device).unwrap();
    // Training needs an autodiff device.
    assert!(matches!(train(&mut net, &cache, &TrainConfig::paper(1), None, |_| {}), Err(SegError::InvalidInput(_))));
    assert!(matches!(
        train(&mut net, &FeatureCache::new(3, 1), &TrainConfig::paper(1), None, |_| {}),
        Err(SegError::NoTrainingData(_))
    ));
}

#[test]
fn training_resumes_from_its_checkpoint_and_refuses_other_options() {
    let config = tiny_config();
    let device = Device::default();
    let front = FrozenFront::load(&config, "unused".as_ref(), &device).unwrap();
    let cache = tiny_cache(&front, &config, &[0]);
    let dir = std::env::temp_dir().join(format!("seg-net-ckpt-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let ad = device.clone().autodiff();
    let mut net = SegNet::new(config.clone(), &ad).unwrap();
    let r = train(&mut net, &cache, &TrainConfig::paper(2), Some(&dir), |_| {}).unwrap();
    assert_eq!((r.first_epoch, r.epoch_loss.len()), (0, 2));
    let mut again = SegNet::new(config.clone(), &ad).unwrap();
    let r = train(&mut again, &cache, &TrainConfig::paper(3), Some(&dir), |_| {}).unwrap();
    assert_eq!((r.first_epoch, r.epoch_loss.len()), (2, 1));
    let mut other = TrainConfig::paper(4);
    other.lr = 0.5;
    assert!(matches!(train(&mut again, &cache, &other, Some(&dir), |_| {}), Err(SegError::ModelMismatch { .. })));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn test_time_flip_averages_the_image_and_its_mirror_mirrored_back() {
    let config = tiny_config();
    let device = Device::default();
    let front = FrozenFront::load(&config, "unused".as_ref(), &device).unwrap();
    let net = SegNet::new(config.clone(), &device).unwrap();
    let (rgb, depth, _) = scene(0);
    let d = encode_depth(config.depth, &depth, &cam()).unwrap().unwrap();
    let views = front.extract_views(&rgb, Some(&d), true).unwrap();
    assert_eq!(views.iter().map(|v| v.flipped).collect::<Vec<_>>(), [false, true]);
    let (plain, flipped) = (net.segment(&views[0]).unwrap(), net.segment(&views[1]).unwrap());
    // The mirrored view's probabilities come back in the image's frame: the
    // mirrored image's, mirrored (the raw-depth encoding mirrors with it).
    let of_mirror = net.segment(&front.extract(&rgb.flipped_x(), Some(&d.flipped_x()), false).unwrap()).unwrap();
    let n = (W * H) as usize;
    let mut differs = false;
    for k in 0..config.planes() {
        for i in 0..n {
            let (x, y) = (i % W as usize, i / W as usize);
            let twin = of_mirror.plane(k)[y * W as usize + (W as usize - 1 - x)];
            assert!((flipped.plane(k)[i] - twin).abs() < 1e-4, "plane {k} pixel ({x}, {y})");
            differs |= (flipped.plane(k)[i] - plain.plane(k)[i]).abs() > 1e-3;
        }
    }
    assert!(differs, "the two views agree everywhere: the test shows nothing");
    // Both views: their mean (averaging commutes with the resampling).
    let both = net.segment_views(&views).unwrap();
    for ((b, p), f) in both.as_slice().iter().zip(plain.as_slice()).zip(flipped.as_slice()) {
        assert!((b - 0.5 * (p + f)).abs() < 1e-5);
    }
    let segmenter = Segmenter::new(front, &net).unwrap();
    assert!(!segmenter.flip_test());
    assert_eq!(segmenter.segment(&rgb, Some(&d)).unwrap(), plain);
    let segmenter = segmenter.with_flip_test(true);
    assert_eq!(segmenter.segment(&rgb, Some(&d)).unwrap(), both);
    // No views, or views of two images: typed errors.
    assert!(matches!(net.segment_views(&[]), Err(SegError::InvalidInput(_))));
    let front = FrozenFront::load(&config, "unused".as_ref(), &device).unwrap();
    let (small, small_d) = (RgbImage::new_black(W / 2, H), RgbImage::new_black(W / 2, H));
    let other = front.extract(&small, Some(&small_d), false).unwrap();
    let e = net.segment_views(&[views[0].clone(), other]).unwrap_err();
    assert!(e.to_string().contains("different images"), "{e}");
}
