//! Rendering a scene for a sensor rig: colour, exact and sensor depth,
//! instance and class labels, visible boxes and fractions, poses.

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use rgbd_fusion::{CameraIntrinsics, DepthImage, RgbImage};

use crate::objects::Material;
use crate::raster::{Drawable, GBuffer, coverage_alone, rasterize};
use crate::rng::Rng;
use crate::scene::{Scene, SceneKind};
use crate::sensor::{PixelSample, SensorParams, kinect_neighbourhood, kinect_pixel, sr300_pixel};
use crate::texture::albedo;

/// Which depth technology a unit has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DepthTechnology {
    /// Intel SR300 structured light.
    Sr300,
    /// Kinect v2 time of flight.
    KinectV2,
}

/// One RGB-D unit of a rig.
#[derive(Debug, Clone)]
pub struct UnitSpec {
    /// Name (`upper`, `lower`, `kinect`).
    pub name: String,
    /// Depth technology.
    pub technology: DepthTechnology,
    /// Colour camera.
    pub color: CameraIntrinsics,
    /// Depth camera.
    pub depth: CameraIntrinsics,
    /// Depth-camera-to-colour-camera transform.
    pub color_from_depth: Isometry3<f64>,
    /// Pose of this unit's colour camera relative to the rig's reference
    /// camera (unit 0's colour camera).
    pub reference_from_color: Isometry3<f64>,
}

/// A set of RGB-D units mounted together.
#[derive(Debug, Clone)]
pub struct Rig {
    /// The units; unit 0's colour camera is the reference camera.
    pub units: Vec<UnitSpec>,
    /// Sensor-model parameters.
    pub sensor: SensorParams,
}

fn cam(fx: f64, w: u32, h: u32) -> CameraIntrinsics {
    CameraIntrinsics::new(fx, fx, (w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0, w, h).expect("valid intrinsics")
}

impl Rig {
    /// Two SR300 units on one wrist, the second rotated 180° about its
    /// optical axis, 2.8 cm apart (colour 960 × 540, depth 640 × 480).
    pub fn dual_sr300(sensor: SensorParams) -> Self {
        let color = cam(700.0, 960, 540);
        let depth = cam(475.0, 640, 480);
        let color_from_depth = Isometry3::translation(0.0257, -0.0007, 0.0043);
        let lower = Isometry3::from_parts(
            Translation3::new(-0.028, 0.0, -0.002),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI),
        );
        let unit = |name: &str, reference_from_color| UnitSpec {
            name: name.into(),
            technology: DepthTechnology::Sr300,
            color,
            depth,
            color_from_depth,
            reference_from_color,
        };
        Rig { units: vec![unit("upper", Isometry3::identity()), unit("lower", lower)], sensor }
    }

    /// A Kinect v2: colour 1920 × 1080, ToF depth 512 × 424.
    pub fn kinect_v2(sensor: SensorParams) -> Self {
        let unit = UnitSpec {
            name: "kinect".into(),
            technology: DepthTechnology::KinectV2,
            color: cam(1060.0, 1920, 1080),
            depth: cam(365.0, 512, 424),
            color_from_depth: Isometry3::translation(0.052, 0.0, 0.0),
            reference_from_color: Isometry3::identity(),
        };
        Rig { units: vec![unit], sensor }
    }

    /// The default rig of a scene kind (SR300 pair for shelf and tote,
    /// Kinect v2 for the workbench).
    pub fn default_for(kind: SceneKind, sensor: SensorParams) -> Self {
        match kind {
            SceneKind::Shelf | SceneKind::Tote => Self::dual_sr300(sensor),
            SceneKind::Workbench => Self::kinect_v2(sensor),
        }
    }
}

/// Ground truth of one object in one camera.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ObjectTruth {
    /// Instance id.
    pub instance_id: u16,
    /// Class id (0 = distractor).
    pub class_id: u8,
    /// Visible pixels.
    pub visible_pixels: usize,
    /// Visible pixels / pixels it covers when drawn alone (0 when hidden or out of view).
    pub visible_fraction: f32,
    /// Visible box `[x0, y0, x1, y1]` (inclusive pixels), if visible.
    pub visible_box: Option<[u32; 4]>,
}

/// Everything rendered for one unit.
#[derive(Debug, Clone)]
pub struct UnitFrame {
    /// Unit name.
    pub name: String,
    /// Colour image.
    pub color: RgbImage,
    /// Exact depth in the colour camera.
    pub depth_exact_color: DepthImage,
    /// Exact depth in the depth camera.
    pub depth_exact: DepthImage,
    /// Sensor depth in the depth camera.
    pub depth_sensor: DepthImage,
    /// Instance id per colour pixel (0 = background).
    pub instance: Vec<u16>,
    /// Class id per colour pixel (0 = background or distractor).
    pub class: Vec<u8>,
    /// Per-object truth in the colour camera.
    pub objects: Vec<ObjectTruth>,
    /// Pose of the colour camera.
    pub world_from_color: Isometry3<f64>,
    /// Pose of the depth camera.
    pub world_from_depth: Isometry3<f64>,
}

/// A rendered frame: one [`UnitFrame`] per rig unit.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Per unit, in rig order.
    pub units: Vec<UnitFrame>,
    /// Pose of the reference camera.
    pub world_from_reference: Isometry3<f64>,
}

/// Camera pose looking from `eye` at `target` (camera z forward, y down).
pub fn look_at(eye: Point3<f64>, target: Point3<f64>, up: Vector3<f64>) -> Isometry3<f64> {
    let z = (target - eye).normalize();
    let x = z.cross(&up).normalize();
    let y = z.cross(&x);
    let rot = Rotation3::from_basis_unchecked(&[x, y, z]);
    Isometry3::from_parts(Translation3::from(eye.coords), UnitQuaternion::from_rotation_matrix(&rot))
}

/// A random viewpoint of the reference camera for the scene (seeded).
pub fn sample_view(scene: &Scene, seed: u64) -> Isometry3<f64> {
    let mut rng = Rng::new(seed ^ 0x7137);
    let c = &scene.container;
    let o = c.world_from_container * Point3::origin();
    match scene.kind {
        SceneKind::Shelf => {
            let eye =
                o + Vector3::new(-0.5 * c.size_m.x - rng.f64(0.22, 0.38), rng.f64(-0.06, 0.06), rng.f64(0.12, 0.22));
            let target = o + Vector3::new(rng.f64(-0.05, 0.1), rng.f64(-0.03, 0.03), rng.f64(0.04, 0.09));
            look_at(eye, target, Vector3::z())
        }
        SceneKind::Tote => {
            let eye = o + Vector3::new(rng.f64(-0.08, 0.08), rng.f64(-0.05, 0.05), rng.f64(0.6, 0.8));
            let target = o + Vector3::new(rng.f64(-0.03, 0.03), rng.f64(-0.03, 0.03), 0.0);
            // Image rows along the tote's short side: the whole tote is in view.
            look_at(eye, target, Vector3::y())
        }
        SceneKind::Workbench => {
            let eye = o + Vector3::new(-0.9 - rng.f64(0.0, 0.2), rng.f64(-0.2, 0.2), rng.f64(0.55, 0.75));
            let target = o + Vector3::new(rng.f64(-0.05, 0.15), rng.f64(-0.1, 0.1), 0.05);
            look_at(eye, target, Vector3::z())
        }
    }
}

struct Item<'a> {
    drawable: Drawable<'a>,
    material: Material,
    color: [f32; 3],
    texture_seed: u64,
    instance: u16,
    class: u8,
}

fn items<'a>(scene: &'a Scene, world_from_camera: &Isometry3<f64>) -> Vec<Item<'a>> {
    let camera_from_world = world_from_camera.inverse();
    let mut v: Vec<Item<'a>> = scene
        .objects
        .iter()
        .map(|o| Item {
            drawable: Drawable { mesh: &o.mesh, camera_from_mesh: camera_from_world * o.world_from_object },
            material: o.material,
            color: o.color,
            texture_seed: o.texture_seed,
            instance: o.instance_id,
            class: o.class_id,
        })
        .collect();
    v.extend(scene.statics.iter().map(|s| Item {
        drawable: Drawable { mesh: &s.mesh, camera_from_mesh: camera_from_world },
        material: s.material,
        color: s.color,
        texture_seed: 0,
        instance: 0,
        class: 0,
    }));
    v
}

fn render_gbuffer(intr: &CameraIntrinsics, items: &[Item<'_>]) -> GBuffer {
    let drawables: Vec<Drawable<'_>> = items
        .iter()
        .map(|i| Drawable { mesh: i.drawable.mesh, camera_from_mesh: i.drawable.camera_from_mesh })
        .collect();
    rasterize(intr, &drawables)
}

fn depth_of(g: &GBuffer) -> DepthImage {
    DepthImage::from_fn(g.width as u32, g.height as u32, |x, y| g.depth[y as usize * g.width + x as usize])
}

/// Lambert + Blinn–Phong under an LED light at `light_cam` (camera frame).
fn shade(g: &GBuffer, items: &[Item<'_>], light_cam: Point3<f32>) -> RgbImage {
    let mut data = vec![0u8; 3 * g.width * g.height];
    data.par_chunks_mut(3 * g.width).enumerate().for_each(|(y, row)| {
        for x in 0..g.width {
            let i = y * g.width + x;
            let d = g.drawable[i];
            let rgb = if d == u32::MAX {
                [0.05, 0.05, 0.06]
            } else {
                let it = &items[d as usize];
                let p = g.point[i];
                let mut n = g.normal[i];
                let v = (-p.coords).normalize();
                if n.dot(&v) < 0.0 {
                    n = -n;
                }
                let l = light_cam - p;
                let dist2 = l.norm_squared().max(0.01);
                let l = l.normalize();
                let a = albedo(it.color, it.material, it.texture_seed, g.uv[i]);
                let diffuse = n.dot(&l).max(0.0) * 0.35 / dist2.clamp(0.09, 4.0);
                let (ks, shininess) = match it.material {
                    Material::Glossy => (0.35, 60.0),
                    Material::Metallic => (0.6, 25.0),
                    Material::Transparent => (0.5, 80.0),
                    Material::White => (0.05, 10.0),
                    _ => (0.03, 8.0),
                };
                let hv = (l + v).normalize();
                let spec = ks * n.dot(&hv).max(0.0).powf(shininess);
                let amb = 0.18;
                [0, 1, 2].map(|c| a[c] * (amb + diffuse.min(1.2)) + spec)
            };
            for c in 0..3 {
                // Gamma-encode to sRGB-ish.
                row[3 * x + c] = (rgb[c].clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8;
            }
        }
    });
    RgbImage::from_vec(g.width as u32, g.height as u32, data).expect("3 bytes per pixel")
}

fn sensor_depth(g: &GBuffer, items: &[Item<'_>], unit: &UnitSpec, sensor: &SensorParams, seed: u64) -> DepthImage {
    let (w, h) = (g.width, g.height);
    if sensor.ideal {
        return depth_of(g);
    }
    let mut out: Vec<f32> = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let d = g.drawable[i];
            let material = (d != u32::MAX).then(|| items[d as usize].material);
            let p = g.point[i];
            let cos_incidence = if p.z > 0.0 { g.normal[i].dot(&(-p.coords).normalize()).abs() } else { 0.0 };
            let s = PixelSample { z: g.depth[i], material, cos_incidence, x: i % w, width: w };
            match unit.technology {
                DepthTechnology::Sr300 => sr300_pixel(&sensor.sr300, &s, seed, i),
                DepthTechnology::KinectV2 => kinect_pixel(&sensor.kinect, &s, seed, i),
            }
        })
        .collect();
    if unit.technology == DepthTechnology::KinectV2 {
        kinect_neighbourhood(&sensor.kinect, &g.depth, &mut out, w, h, seed);
    }
    DepthImage::from_vec_sanitized(w as u32, h as u32, out).expect("size").0
}

/// Renders `scene` with `rig` placed so that its reference camera is at
/// `world_from_reference`. `noise_seed` makes the sensor noise reproducible.
pub fn render(scene: &Scene, rig: &Rig, world_from_reference: &Isometry3<f64>, noise_seed: u64) -> Frame {
    let mut units = Vec::new();
    for (k, unit) in rig.units.iter().enumerate() {
        let world_from_color = world_from_reference * unit.reference_from_color;
        // p_color = color_from_depth · p_depth, so world_from_depth = world_from_color · color_from_depth.
        let world_from_depth = world_from_color * unit.color_from_depth;
        // Colour camera: shading, labels, exact depth.
        let citems = items(scene, &world_from_color);
        let g = render_gbuffer(&unit.color, &citems);
        let color = shade(&g, &citems, Point3::new(0.0, -0.04, 0.0));
        let instance: Vec<u16> =
            g.drawable.iter().map(|&d| if d == u32::MAX { 0 } else { citems[d as usize].instance }).collect();
        let class: Vec<u8> =
            g.drawable.iter().map(|&d| if d == u32::MAX { 0 } else { citems[d as usize].class }).collect();
        let mut objects = Vec::new();
        for (oi, o) in scene.objects.iter().enumerate() {
            let (alone, _) = coverage_alone(&unit.color, &citems[oi].drawable);
            let mut n = 0usize;
            let mut bb: Option<[u32; 4]> = None;
            for (i, &id) in instance.iter().enumerate() {
                if id == o.instance_id {
                    n += 1;
                    let (x, y) = ((i % g.width) as u32, (i / g.width) as u32);
                    bb = Some(match bb {
                        None => [x, y, x, y],
                        Some(b) => [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)],
                    });
                }
            }
            objects.push(ObjectTruth {
                instance_id: o.instance_id,
                class_id: o.class_id,
                visible_pixels: n,
                visible_fraction: if alone == 0 { 0.0 } else { (n as f32 / alone as f32).min(1.0) },
                visible_box: bb,
            });
        }
        // Depth camera.
        let ditems = items(scene, &world_from_depth);
        let gd = render_gbuffer(&unit.depth, &ditems);
        let depth_sensor =
            sensor_depth(&gd, &ditems, unit, &rig.sensor, noise_seed.wrapping_add(k as u64 * 0x1000_0001));
        units.push(UnitFrame {
            name: unit.name.clone(),
            color,
            depth_exact_color: depth_of(&g),
            depth_exact: depth_of(&gd),
            depth_sensor,
            instance,
            class,
            objects,
            world_from_color,
            world_from_depth,
        });
    }
    Frame { units, world_from_reference: *world_from_reference }
}

impl Rig {
    /// Per-pixel depth-camera weights that trust each SR300 unit less
    /// (`weight`) in the image band where the sensor model puts its wall
    /// artefact, for `rgbd_fusion::fusion::DepthSource::pixel_weight`.
    pub fn wall_artifact_weights(&self, unit: usize, weight: f32) -> Vec<f32> {
        let d = &self.units[unit].depth;
        rgbd_fusion::fusion::one_sided_artifact_weights(
            d.width(),
            d.height(),
            self.sensor.sr300.wall_artifact_side_fraction,
            weight,
        )
    }
}

/// The depth sources of a rendered frame, for fusing into the reference
/// (unit 0's colour) camera: unit 0 is [`SourceRole::Upper`], the others
/// [`SourceRole::Lower`]; `pixel_weight[k]` is unit `k`'s per-pixel weight.
///
/// [`SourceRole::Upper`]: rgbd_fusion::fusion::SourceRole::Upper
/// [`SourceRole::Lower`]: rgbd_fusion::fusion::SourceRole::Lower
pub fn fusion_sources<'a>(
    rig: &'a Rig,
    frame: &'a Frame,
    pixel_weight: &[Option<&'a [f32]>],
) -> Vec<rgbd_fusion::fusion::DepthSource<'a>> {
    use rgbd_fusion::fusion::{DepthSource, LinearCalibration, SourceRole};
    rig.units
        .iter()
        .zip(&frame.units)
        .enumerate()
        .map(|(k, (spec, unit))| DepthSource {
            depth: &unit.depth_sensor,
            intrinsics: &spec.depth,
            reference_from_source: spec.reference_from_color * spec.color_from_depth,
            role: if k == 0 { SourceRole::Upper } else { SourceRole::Lower },
            calibration: LinearCalibration::default(),
            pixel_weight: pixel_weight.get(k).copied().flatten(),
        })
        .collect()
}
