//! Depth preparation shared by training and inference, so both nets see
//! at run time exactly what they were trained on: missing depth filled by
//! guided TGV (weights = measurement confidence), then encoded as the
//! setup says (HHA or raw depth).

use std::time::Instant;

use anyhow::Context as _;
use rgbd_fusion::{CameraIntrinsics, DepthImage, RgbImage};
use tgv_upsample::{Plane, TgvParams};

use crate::setup::Setup;

/// A frame's depth, ready for the nets.
#[derive(Debug, Clone)]
pub struct PreparedDepth {
    /// Depth after the fill (metres; 0 = missing when the setup does not fill).
    pub depth: DepthImage,
    /// The 3-channel depth image both nets read.
    pub image: RgbImage,
    /// TGV fill time, ms (0 without a fill).
    pub fill_ms: f64,
    /// Encoding time, ms.
    pub encode_ms: f64,
}

/// Fills `depth` by guided TGV when the setup asks for it (`weight`: the
/// per-pixel confidence, e.g. the fusion's; `None` = 1 where measured),
/// with `rgb`'s grey values as the guide, and encodes it.
///
/// # Errors
/// Sizes that disagree, a frame without any depth measurement, encoding errors.
pub fn prepare_depth(
    setup: &Setup,
    rgb: &RgbImage,
    depth: &DepthImage,
    weight: Option<&[f32]>,
    cam: &CameraIntrinsics,
) -> anyhow::Result<PreparedDepth> {
    let (w, h) = (depth.width() as usize, depth.height() as usize);
    anyhow::ensure!(
        (rgb.width(), rgb.height()) == (depth.width(), depth.height()),
        "colour is {}×{} but depth is {w}×{h}",
        rgb.width(),
        rgb.height()
    );
    let t = Instant::now();
    let depth = if setup.fill_depth {
        let guide = Plane::new(w, h, rgb.luma_unit())?;
        let data = Plane::new(w, h, depth.as_slice().to_vec())?;
        let (filled, _) = match weight {
            Some(wt) => {
                tgv_upsample::tgv_upsample(&data, &Plane::new(w, h, wt.to_vec())?, &guide, &TgvParams::default())
            }
            None => tgv_upsample::fill_missing(&data, &guide, &TgvParams::default()),
        }
        .context("filling the depth (TGV)")?;
        DepthImage::from_vec_sanitized(w as u32, h as u32, filled.into_vec())?.0
    } else {
        depth.clone()
    };
    let fill_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let image = seg_net::encode_depth(setup.depth_encoding.seg_input(), &depth, cam)?
        .context("the setup's depth encoding gives no image")?;
    Ok(PreparedDepth { depth, image, fill_ms, encode_ms: t.elapsed().as_secs_f64() * 1e3 })
}

/// `rgb`, `depth` and `cam` cropped to the setup's crop (unchanged without one).
///
/// # Errors
/// A crop that does not fit the image.
pub fn crop_view(
    setup: &Setup,
    rgb: RgbImage,
    depth: DepthImage,
    cam: CameraIntrinsics,
) -> anyhow::Result<(RgbImage, DepthImage, CameraIntrinsics)> {
    let Some(c) = setup.crop else { return Ok((rgb, depth, cam)) };
    let what = || format!("setup {:?}: crop {}x{}+{}+{}", setup.name, c.width, c.height, c.x0, c.y0);
    Ok((
        rgb.cropped(c).with_context(what)?,
        depth.cropped(c).with_context(what)?,
        cam.cropped(c.x0, c.y0, c.width, c.height).with_context(what)?,
    ))
}
