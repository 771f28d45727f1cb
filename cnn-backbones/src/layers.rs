//! Building blocks shared by the backbones: convolutions built from host
//! weights, frozen BatchNorm and its folding into a convolution.

use burn::module::{Module, ModuleVisitor, Param};
use burn::nn::conv::Conv2d;
use burn::nn::{Linear, PaddingConfig2d};
use burn::tensor::{Device, Tensor, TensorData};
use std::cell::Cell;
use std::sync::{Mutex, MutexGuard, PoisonError};

use crate::weights::{HostTensor, StateDict};

/// A host tensor on `device`.
pub(crate) fn tensor1(t: HostTensor, device: &Device) -> Tensor<1> {
    let n = t.data.len();
    Tensor::from_data(TensorData::new(t.data, [n]), device)
}

/// A 4-D host tensor on `device`.
pub(crate) fn tensor4(t: HostTensor, device: &Device) -> Tensor<4> {
    let s = [t.shape[0], t.shape[1], t.shape[2], t.shape[3]];
    Tensor::from_data(TensorData::new(t.data, s), device)
}

/// How BatchNorm layers of a pretrained network are kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BatchNormMode {
    /// Folded into the preceding convolution's weight and bias (inference:
    /// one op less per layer, same numbers up to rounding).
    #[default]
    Fold,
    /// Kept as separate frozen BatchNorm (running statistics and affine
    /// parameters never updated), for fine-tuning the convolutions.
    Frozen,
}

/// BatchNorm with fixed statistics: `y = (x − mean) / √(var + eps) · γ + β`,
/// stored as the per-channel `scale` and `shift` it reduces to. Neither is
/// trainable.
#[derive(Module, Debug)]
pub struct FrozenBatchNorm {
    /// `γ / √(var + eps)`, per channel.
    pub scale: Param<Tensor<1>>,
    /// `β − mean · scale`, per channel.
    pub shift: Param<Tensor<1>>,
}

impl FrozenBatchNorm {
    /// Applies the per-channel affine map to `[n, c, h, w]`.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let c = self.scale.dims()[0];
        x * self.scale.val().reshape([1, c, 1, 1]) + self.shift.val().reshape([1, c, 1, 1])
    }
}

/// Per-channel `(scale, shift)` of a BatchNorm read from `prefix.{weight,
/// bias, running_mean, running_var}`.
pub(crate) fn take_bn(sd: &mut StateDict, prefix: &str, channels: usize, eps: f32) -> Option<(Vec<f32>, Vec<f32>)> {
    let g = sd.take(&format!("{prefix}.weight"), &[channels]);
    let b = sd.take(&format!("{prefix}.bias"), &[channels]);
    let m = sd.take(&format!("{prefix}.running_mean"), &[channels]);
    let v = sd.take(&format!("{prefix}.running_var"), &[channels]);
    let (g, b, m, v) = (g?, b?, m?, v?);
    let scale: Vec<f32> = g.data.iter().zip(&v.data).map(|(g, v)| g / (v + eps).sqrt()).collect();
    let shift = b.data.iter().zip(&m.data).zip(&scale).map(|((b, m), s)| b - m * s).collect();
    Some((scale, shift))
}

/// Reads a PyTorch `Linear` (`prefix.weight` `[d_out, d_in]`, `prefix.bias`)
/// as burn's `Linear` (weight stored `[d_in, d_out]`).
pub(crate) fn take_linear(
    sd: &mut StateDict,
    prefix: &str,
    d_in: usize,
    d_out: usize,
    device: &Device,
) -> Option<Linear> {
    let w = sd.take(&format!("{prefix}.weight"), &[d_out, d_in]);
    let b = sd.take(&format!("{prefix}.bias"), &[d_out]);
    let (w, b) = (w?, b?);
    let wt = Tensor::<2>::from_data(TensorData::new(w.data, [d_out, d_in]), device).transpose();
    Some(Linear { weight: Param::from_tensor(wt), bias: Some(Param::from_tensor(tensor1(b, device))) })
}

/// A convolution followed by an optional frozen BatchNorm (absent when folded).
#[derive(Module, Debug)]
pub struct ConvBn {
    /// The convolution (with the folded BatchNorm as bias in `Fold` mode).
    pub conv: Conv2d,
    /// The BatchNorm in `Frozen` mode.
    pub bn: Option<FrozenBatchNorm>,
}

impl ConvBn {
    /// Convolution then BatchNorm.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let y = self.conv.forward(x);
        match &self.bn {
            Some(bn) => bn.forward(y),
            None => y,
        }
    }
}

/// Geometry of one convolution.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ConvSpec {
    pub c_in: usize,
    pub c_out: usize,
    pub kernel: usize,
    pub stride: usize,
    pub groups: usize,
    pub padding: Pad,
}

/// Padding rule.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Pad {
    /// TensorFlow "SAME": total `max((⌈n/s⌉ − 1)·s + k − n, 0)`, smaller half first.
    TfSame,
    /// Symmetric explicit padding.
    Explicit(usize),
}

fn make_conv(spec: ConvSpec, weight: Tensor<4>, bias: Option<Tensor<1>>) -> Conv2d {
    let padding = match spec.padding {
        Pad::TfSame => PaddingConfig2d::Same,
        Pad::Explicit(p) => PaddingConfig2d::Explicit(p, p, p, p),
    };
    Conv2d {
        weight: Param::from_tensor(weight),
        bias: bias.map(Param::from_tensor),
        stride: [spec.stride; 2],
        kernel_size: [spec.kernel; 2],
        dilation: [1, 1],
        groups: spec.groups,
        padding,
    }
}

fn weight_shape(spec: ConvSpec) -> [usize; 4] {
    [spec.c_out, spec.c_in / spec.groups, spec.kernel, spec.kernel]
}

/// Reads `conv_key` and `bias_key` as a plain convolution with bias.
pub(crate) fn take_conv(
    sd: &mut StateDict,
    spec: ConvSpec,
    conv_key: &str,
    bias_key: &str,
    device: &Device,
) -> Option<Conv2d> {
    let w = sd.take(conv_key, &weight_shape(spec));
    let b = sd.take(bias_key, &[spec.c_out]);
    let (w, b) = (w?, b?);
    Some(make_conv(spec, tensor4(w, device), Some(tensor1(b, device))))
}

/// Reads a bias-free convolution and its BatchNorm, folded or frozen.
pub(crate) fn take_conv_bn(
    sd: &mut StateDict,
    spec: ConvSpec,
    conv_key: &str,
    bn_prefix: &str,
    eps: f32,
    mode: BatchNormMode,
    device: &Device,
) -> Option<ConvBn> {
    let w = sd.take(conv_key, &weight_shape(spec));
    let bn = take_bn(sd, bn_prefix, spec.c_out, eps);
    let (mut w, (scale, shift)) = (w?, bn?);
    let n = spec.c_out;
    match mode {
        BatchNormMode::Fold => {
            let per_out = w.data.len() / spec.c_out;
            for (o, chunk) in w.data.chunks_mut(per_out).enumerate() {
                chunk.iter_mut().for_each(|v| *v *= scale[o]);
            }
            let bias = Tensor::from_data(TensorData::new(shift, [n]), device);
            Some(ConvBn { conv: make_conv(spec, tensor4(w, device), Some(bias)), bn: None })
        }
        BatchNormMode::Frozen => {
            let scale =
                Param::from_tensor(Tensor::from_data(TensorData::new(scale, [n]), device)).set_require_grad(false);
            let shift =
                Param::from_tensor(Tensor::from_data(TensorData::new(shift, [n]), device)).set_require_grad(false);
            Some(ConvBn { conv: make_conv(spec, tensor4(w, device), None), bn: Some(FrozenBatchNorm { scale, shift }) })
        }
    }
}

/// A randomly initialised convolution (He-normal weights, zero bias), for
/// layers trained from scratch.
pub(crate) fn random_conv(spec: ConvSpec, seed: u64, device: &Device) -> Conv2d {
    let shape = weight_shape(spec);
    let fan_in = (shape[1] * shape[2] * shape[3]) as f32;
    let std = (2.0 / fan_in).sqrt();
    let n: usize = shape.iter().product();
    let mut rng = <rand::rngs::Xoshiro256PlusPlus as rand::SeedableRng>::seed_from_u64(seed);
    let data: Vec<f32> =
        (0..n).map(|_| rand::RngExt::sample::<f32, _>(&mut rng, rand_distr::StandardNormal) * std).collect();
    let w = Tensor::from_data(TensorData::new(data, shape), device);
    let b = Tensor::zeros([spec.c_out], device);
    make_conv(spec, w, Some(b))
}

/// ReLU6.
pub(crate) fn relu6(x: Tensor<4>) -> Tensor<4> {
    x.clamp(0.0, 6.0)
}

/// Receptive field (pixels) of a stack of `(kernel, stride)` layers.
pub(crate) fn receptive_field(layers: &[(usize, usize)]) -> usize {
    let (mut rf, mut jump) = (1usize, 1usize);
    for &(k, s) in layers {
        rf += (k - 1) * jump;
        jump *= s;
    }
    rf
}

/// Draws the initial values of every not yet initialised parameter of
/// `module` now, from its device's random number generator as it stands.
/// burn draws a fresh parameter's values when it is first read, so a net
/// built right after seeding the device would otherwise take its values
/// from whatever drew random numbers in between; seed, build, then call
/// this for an initialisation that depends on the seed alone.
pub fn initialize_now<M: Module>(module: &M) {
    struct Touch;
    impl ModuleVisitor for Touch {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            // Reading a lazy parameter initialises and caches it.
            let _ = param.val();
        }
    }
    module.visit(&mut Touch);
}

/// `build()` run with `device` seeded to `seed`, its parameters drawn at
/// once ([`initialize_now`]), while holding the random stream
/// ([`hold_random_stream`]): seeded nets built on several threads at the
/// same time each get the values of their seed instead of draws
/// interleaved with another's.
pub fn build_seeded<M: Module>(device: &Device, seed: u64, build: impl FnOnce() -> M) -> M {
    let _only_this_build = hold_random_stream();
    device.seed(seed);
    let module = build();
    initialize_now(&module);
    module
}

/// Exclusive use of the backend's random number generator, held by one
/// thread until dropped ([`hold_random_stream`]).
#[derive(Debug)]
#[must_use = "the random stream is held only while the guard lives"]
pub struct RandomStream {
    /// `None` when this thread already held the stream (a nested hold).
    guard: Option<MutexGuard<'static, ()>>,
}

static RANDOM_STREAM: Mutex<()> = Mutex::new(());

thread_local! {
    /// Whether this thread holds [`RANDOM_STREAM`].
    static HOLDS_STREAM: Cell<bool> = const { Cell::new(false) };
}

/// Waits until no other thread holds the random stream, then holds it
/// until the returned guard is dropped.
///
/// burn's CPU backend (and its others) keep **one** random number
/// generator per process: `Device::seed` reseeds it for every thread, and
/// every dropout mask or fresh parameter draws from it. Two trainings on
/// two threads would each move the other's stream and neither would be
/// repeatable. Seeding and the draws that follow belong under one hold:
/// [`build_seeded`] holds it, and the detector's and segmenter's training
/// loops hold it over each epoch (they reseed at its start). A thread that
/// already holds the stream may hold it again (the inner guard does
/// nothing), so code run inside a hold, such as a training progress
/// callback, can build seeded nets without deadlocking.
///
/// ```
/// use burn::tensor::{Device, Distribution, Tensor};
/// use cnn_backbones::layers::hold_random_stream;
///
/// fn seeded_draw(seed: u64) -> Vec<f32> {
///     let device = Device::default();
///     let _stream = hold_random_stream();
///     device.seed(seed);
///     let values = Tensor::<1>::random([8], Distribution::Default, &device);
///     values.into_data().to_vec().unwrap()
/// }
/// // Another thread seeding and drawing all the while cannot get between
/// // this thread's seed and its draw.
/// let other = std::thread::spawn(|| (0..50).map(|_| seeded_draw(99)).last());
/// let first = seeded_draw(7);
/// for _ in 0..50 {
///     assert_eq!(seeded_draw(7), first);
/// }
/// assert_ne!(other.join().unwrap(), Some(first));
/// ```
pub fn hold_random_stream() -> RandomStream {
    if HOLDS_STREAM.with(Cell::get) {
        return RandomStream { guard: None };
    }
    let guard = RANDOM_STREAM.lock().unwrap_or_else(PoisonError::into_inner);
    HOLDS_STREAM.with(|h| h.set(true));
    RandomStream { guard: Some(guard) }
}

impl Drop for RandomStream {
    fn drop(&mut self) {
        if let Some(guard) = self.guard.take() {
            HOLDS_STREAM.with(|h| h.set(false));
            drop(guard);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::mpsc;
    use std::time::Duration;

    #[test]
    fn the_random_stream_is_held_by_one_thread_and_nests_within_it() {
        let outer = hold_random_stream();
        // A nested hold on the same thread returns at once (no deadlock).
        let inner = hold_random_stream();
        drop(inner);
        // Another thread waits while this one still holds the stream...
        let (tx, rx) = mpsc::channel();
        let other = std::thread::spawn(move || {
            let _stream = hold_random_stream();
            tx.send(()).unwrap();
        });
        assert!(rx.recv_timeout(Duration::from_millis(200)).is_err(), "the other thread got the stream");
        // ...and gets it once the outer hold (not the inner one) is dropped.
        drop(outer);
        rx.recv_timeout(Duration::from_secs(30)).expect("the stream was not released");
        other.join().unwrap();
    }
}
