//! The bilinear RoI sampler against known answers and finite differences.

use burn::tensor::{Device, Tensor, TensorData};
use densecap_net::roi::RoiSampler;

fn values<const D: usize>(t: &Tensor<D>) -> Vec<f32> {
    t.to_data().try_to_vec::<f32>().unwrap()
}

/// Features `f(c, y, x) = a_c + b_c·x + d_c·y`: bilinear sampling of a
/// linear function is exact, so each sample equals the function at its position.
fn ramp(c: usize, h: usize, w: usize, device: &Device) -> (Tensor<4>, impl Fn(usize, f32, f32) -> f32) {
    let coef = |ch: usize| (1.0 + ch as f32, 0.5 - 0.25 * ch as f32, 2.0 + ch as f32);
    let mut data = Vec::new();
    for ch in 0..c {
        for y in 0..h {
            for x in 0..w {
                let (a, b, d) = coef(ch);
                data.push(a + b * x as f32 + d * y as f32);
            }
        }
    }
    let f = move |ch: usize, fx: f32, fy: f32| {
        let (a, b, d) = coef(ch);
        a + b * fx + d * fy
    };
    (Tensor::from_data(TensorData::new(data, [1, c, h, w]), device), f)
}

#[test]
fn samples_a_linear_map_exactly() {
    let device = Device::default();
    let (feat, f) = ramp(2, 6, 8, &device);
    let sampler = RoiSampler { output_size: 3, stride: 16 };
    // Box in input pixels; sample centres at x0 + (i + ½)/3 · w.
    let b = [20.0f32, 30.0, 80.0, 60.0];
    let boxes = Tensor::<2>::from_data(TensorData::new(b.to_vec(), [1, 4]), &device);
    let out = values(&sampler.forward(feat, boxes).unwrap()); // [1, 9, 2]
    for iy in 0..3 {
        for ix in 0..3 {
            let x = b[0] + (ix as f32 + 0.5) / 3.0 * (b[2] - b[0]);
            let y = b[1] + (iy as f32 + 0.5) / 3.0 * (b[3] - b[1]);
            let (fx, fy) = ((x + 0.5) / 16.0 - 0.5, (y + 0.5) / 16.0 - 0.5);
            for ch in 0..2 {
                let got = out[(iy * 3 + ix) * 2 + ch];
                assert!(
                    (got - f(ch, fx, fy)).abs() < 1e-4,
                    "sample ({ix}, {iy}) channel {ch}: {got} vs {}",
                    f(ch, fx, fy)
                );
            }
        }
    }
}

#[test]
fn gradient_matches_finite_differences() {
    let device = Device::default().autodiff();
    let (c, h, w) = (2usize, 5usize, 7usize);
    // Smooth-ish but not linear features, so the box gradient is non-trivial.
    let feat_host: Vec<f32> = (0..c * h * w).map(|i| ((i as f32) * 0.37).sin() + 0.1 * (i % 5) as f32).collect();
    let boxes_host = vec![13.0f32, 9.0, 71.0, 57.0, 30.0, 20.0, 95.0, 70.0];
    let sampler = RoiSampler { output_size: 2, stride: 16 };
    let r = 2;
    let weights: Vec<f32> = (0..r * 4 * c).map(|i| ((i as f32) * 1.3).cos()).collect();
    let loss_of = |feat: &[f32], boxes: &[f32], device: &Device| -> Tensor<1> {
        let f = Tensor::<4>::from_data(TensorData::new(feat.to_vec(), [1, c, h, w]), device);
        let b = Tensor::<2>::from_data(TensorData::new(boxes.to_vec(), [r, 4]), device);
        let wt = Tensor::<3>::from_data(TensorData::new(weights.clone(), [r, 4, c]), device);
        (sampler.forward(f, b).unwrap() * wt).sum()
    };
    // Analytic gradients.
    let f = Tensor::<4>::from_data(TensorData::new(feat_host.clone(), [1, c, h, w]), &device).require_grad();
    let b = Tensor::<2>::from_data(TensorData::new(boxes_host.clone(), [r, 4]), &device).require_grad();
    let wt = Tensor::<3>::from_data(TensorData::new(weights.clone(), [r, 4, c]), &device);
    let loss = (sampler.forward(f.clone(), b.clone()).unwrap() * wt).sum();
    let grads = loss.backward();
    let gf = values(&f.grad(&grads).expect("feature gradient"));
    let gb = values(&b.grad(&grads).expect("box gradient"));
    let plain = Device::default();
    let eval = |feat: &[f32], boxes: &[f32]| values(&loss_of(feat, boxes, &plain))[0] as f64;
    // Features: the loss is linear in them, so central differences are exact up to rounding.
    for i in (0..feat_host.len()).step_by(3) {
        let (mut p, mut m) = (feat_host.clone(), feat_host.clone());
        p[i] += 0.5;
        m[i] -= 0.5;
        let fd = (eval(&p, &boxes_host) - eval(&m, &boxes_host)) as f32;
        assert!((fd - gf[i]).abs() < 1e-3, "feature {i}: finite difference {fd} vs gradient {}", gf[i]);
    }
    // Boxes: piecewise smooth; a 0.05 px step stays inside one bilinear cell here.
    let mut nonzero = 0;
    for i in 0..boxes_host.len() {
        let (mut p, mut m) = (boxes_host.clone(), boxes_host.clone());
        p[i] += 0.05;
        m[i] -= 0.05;
        let fd = ((eval(&feat_host, &p) - eval(&feat_host, &m)) / 0.1) as f32;
        assert!(
            (fd - gb[i]).abs() < 2e-3 + 0.02 * fd.abs(),
            "box coordinate {i}: finite difference {fd} vs gradient {}",
            gb[i]
        );
        if gb[i].abs() > 1e-3 {
            nonzero += 1;
        }
    }
    assert!(nonzero >= 6, "box gradients should mostly be non-zero: {gb:?}");
}

#[test]
fn bad_boxes_are_errors() {
    let device = Device::default();
    let feat = Tensor::<4>::zeros([1, 2, 3, 3], &device);
    let sampler = RoiSampler { output_size: 7, stride: 16 };
    let nan = Tensor::<2>::from_data(TensorData::new(vec![0.0f32, f32::NAN, 5.0, 5.0], [1, 4]), &device);
    assert!(sampler.forward(feat.clone(), nan).is_err());
    let wrong = Tensor::<2>::zeros([2, 3], &device);
    assert!(sampler.forward(feat.clone(), wrong).is_err());
    let batch2 = Tensor::<4>::zeros([2, 2, 3, 3], &device);
    assert!(sampler.forward(batch2, Tensor::<2>::zeros([1, 4], &device)).is_err());
}
