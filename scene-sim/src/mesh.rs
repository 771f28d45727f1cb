//! Triangle meshes of the parameterised object shapes.

use nalgebra::{Point3, Vector3};

use crate::objects::{ObjectClass, ShapeKind};

/// An indexed triangle mesh with per-vertex normals and texture coordinates.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions, m, in the object frame.
    pub positions: Vec<Point3<f32>>,
    /// Unit vertex normals.
    pub normals: Vec<Vector3<f32>>,
    /// Texture coordinates in [0, 1]².
    pub uvs: Vec<[f32; 2]>,
    /// Counter-clockwise triangles (seen from outside).
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    fn push_vertex(&mut self, p: Point3<f32>, n: Vector3<f32>, uv: [f32; 2]) -> u32 {
        self.positions.push(p);
        self.normals.push(n);
        self.uvs.push(uv);
        self.positions.len() as u32 - 1
    }

    /// Appends another mesh.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.uvs.extend_from_slice(&other.uvs);
        self.triangles.extend(other.triangles.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base]));
    }

    /// Moves every vertex by `t`.
    pub fn translate(mut self, t: Vector3<f32>) -> Self {
        for p in &mut self.positions {
            *p += t;
        }
        self
    }

    /// Axis-aligned bounds `(min, max)` of the vertices.
    pub fn bounds(&self) -> (Point3<f32>, Point3<f32>) {
        let mut lo = Point3::new(f32::INFINITY, f32::INFINITY, f32::INFINITY);
        let mut hi = Point3::new(f32::NEG_INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY);
        for p in &self.positions {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        (lo, hi)
    }

    /// A box with half extents `h`, centred at the origin, flat-shaded.
    pub fn cuboid(h: Vector3<f32>) -> Self {
        let mut m = Mesh::default();
        // (normal axis, sign) for the six faces.
        for axis in 0..3 {
            for sign in [1.0f32, -1.0] {
                let mut n = Vector3::zeros();
                n[axis] = sign;
                let (u_ax, v_ax) = ((axis + 1) % 3, (axis + 2) % 3);
                let corner = |su: f32, sv: f32| {
                    let mut p = Vector3::zeros();
                    p[axis] = sign * h[axis];
                    p[u_ax] = su * h[u_ax];
                    p[v_ax] = sv * h[v_ax];
                    Point3::from(p)
                };
                let i0 = m.push_vertex(corner(-1.0, -1.0), n, [0.0, 0.0]);
                let i1 = m.push_vertex(corner(1.0, -1.0), n, [1.0, 0.0]);
                let i2 = m.push_vertex(corner(1.0, 1.0), n, [1.0, 1.0]);
                let i3 = m.push_vertex(corner(-1.0, 1.0), n, [0.0, 1.0]);
                // u × v = +axis for sign +1; flip the winding for sign −1.
                if sign > 0.0 {
                    m.triangles.extend([[i0, i1, i2], [i0, i2, i3]]);
                } else {
                    m.triangles.extend([[i0, i2, i1], [i0, i3, i2]]);
                }
            }
        }
        m
    }

    /// An upright cylinder (axis z) of radius `r` and height `h`, centred.
    pub fn cylinder(r: f32, h: f32, segments: usize) -> Self {
        let mut m = Mesh::default();
        let hz = 0.5 * h;
        for i in 0..=segments {
            let a = i as f32 / segments as f32 * std::f32::consts::TAU;
            let (s, c) = a.sin_cos();
            let n = Vector3::new(c, s, 0.0);
            let u = i as f32 / segments as f32;
            m.push_vertex(Point3::new(r * c, r * s, -hz), n, [u, 0.0]);
            m.push_vertex(Point3::new(r * c, r * s, hz), n, [u, 1.0]);
        }
        for i in 0..segments as u32 {
            let (a, b, c, d) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
            m.triangles.extend([[a, c, d], [a, d, b]]);
        }
        for (z, sign) in [(hz, 1.0f32), (-hz, -1.0)] {
            let n = Vector3::new(0.0, 0.0, sign);
            let centre = m.push_vertex(Point3::new(0.0, 0.0, z), n, [0.5, 0.5]);
            let first = m.positions.len() as u32;
            for i in 0..=segments {
                let a = i as f32 / segments as f32 * std::f32::consts::TAU;
                let (s, c) = a.sin_cos();
                m.push_vertex(Point3::new(r * c, r * s, z), n, [0.5 + 0.5 * c, 0.5 + 0.5 * s]);
            }
            for i in 0..segments as u32 {
                let (a, b) = (first + i, first + i + 1);
                if sign > 0.0 { m.triangles.push([centre, a, b]) } else { m.triangles.push([centre, b, a]) }
            }
        }
        m
    }

    /// A UV sphere of radius `r`.
    pub fn sphere(r: f32, segments: usize) -> Self {
        let mut m = Mesh::default();
        let rings = segments / 2;
        for j in 0..=rings {
            let t = j as f32 / rings as f32 * std::f32::consts::PI;
            for i in 0..=segments {
                let a = i as f32 / segments as f32 * std::f32::consts::TAU;
                let n = Vector3::new(t.sin() * a.cos(), t.sin() * a.sin(), t.cos());
                m.push_vertex(Point3::from(n * r), n, [i as f32 / segments as f32, j as f32 / rings as f32]);
            }
        }
        let row = segments as u32 + 1;
        for j in 0..rings as u32 {
            for i in 0..segments as u32 {
                let (a, b, c, d) = (j * row + i, j * row + i + 1, (j + 1) * row + i, (j + 1) * row + i + 1);
                m.triangles.extend([[a, c, d], [a, d, b]]);
            }
        }
        m
    }

    /// A torus around z: major radius `big_r`, tube radius `r`.
    pub fn torus(big_r: f32, r: f32, segments: usize) -> Self {
        let mut m = Mesh::default();
        let tube = segments / 2;
        for i in 0..=segments {
            let a = i as f32 / segments as f32 * std::f32::consts::TAU;
            let (sa, ca) = a.sin_cos();
            for j in 0..=tube {
                let b = j as f32 / tube as f32 * std::f32::consts::TAU;
                let (sb, cb) = b.sin_cos();
                let n = Vector3::new(ca * cb, sa * cb, sb);
                let p = Point3::new((big_r + r * cb) * ca, (big_r + r * cb) * sa, r * sb);
                m.push_vertex(p, n, [i as f32 / segments as f32, j as f32 / tube as f32]);
            }
        }
        let row = tube as u32 + 1;
        for i in 0..segments as u32 {
            for j in 0..tube as u32 {
                let (a, b, c, d) = (i * row + j, i * row + j + 1, (i + 1) * row + j, (i + 1) * row + j + 1);
                m.triangles.extend([[a, c, d], [a, d, b]]);
            }
        }
        m
    }

    /// A soft bag: a subdivided box pulled towards its inscribed ellipsoid
    /// (`puff` in [0, 1]), with smooth normals.
    pub fn bag(h: Vector3<f32>, puff: f32, subdiv: usize) -> Self {
        let mut m = Mesh::default();
        for axis in 0..3 {
            for sign in [1.0f32, -1.0] {
                let (u_ax, v_ax) = ((axis + 1) % 3, (axis + 2) % 3);
                let first = m.positions.len() as u32;
                for j in 0..=subdiv {
                    for i in 0..=subdiv {
                        let (su, sv) = (i as f32 / subdiv as f32 * 2.0 - 1.0, j as f32 / subdiv as f32 * 2.0 - 1.0);
                        let mut q = Vector3::zeros();
                        q[axis] = sign;
                        q[u_ax] = su;
                        q[v_ax] = sv;
                        // Unit cube point → blend with its sphere projection.
                        let s = q.normalize();
                        let b = q * (1.0 - puff) + s * puff;
                        let p = Point3::new(b.x * h.x, b.y * h.y, b.z * h.z);
                        let n = Vector3::new(b.x / h.x, b.y / h.y, b.z / h.z).normalize();
                        m.push_vertex(p, n, [i as f32 / subdiv as f32, j as f32 / subdiv as f32]);
                    }
                }
                let row = subdiv as u32 + 1;
                for j in 0..subdiv as u32 {
                    for i in 0..subdiv as u32 {
                        let (a, b, c, d) = (
                            first + j * row + i,
                            first + j * row + i + 1,
                            first + (j + 1) * row + i,
                            first + (j + 1) * row + i + 1,
                        );
                        if sign > 0.0 {
                            m.triangles.extend([[a, b, d], [a, d, c]]);
                        } else {
                            m.triangles.extend([[a, d, b], [a, c, d]]);
                        }
                    }
                }
            }
        }
        m
    }

    /// The mesh of an object class, centred on its bounding box, with its
    /// edges along x, y, z in the order of [`ObjectClass::size_cm`] (for
    /// cylinders the axis is the edge that differs from the other two).
    pub fn for_class(class: &ObjectClass) -> Self {
        let [a, b, c] = class.size_cm.map(|v| v * 0.01);
        let h = Vector3::new(0.5 * a, 0.5 * b, 0.5 * c);
        match class.shape {
            ShapeKind::Box | ShapeKind::Slab => Mesh::cuboid(h),
            ShapeKind::Bag => Mesh::bag(h, 0.45, 4),
            ShapeKind::Sphere => Mesh::sphere(0.5 * a, 16),
            ShapeKind::Torus => {
                let outer = 0.5 * a.max(b);
                let tube = (0.5 * c).min(0.4 * outer);
                Mesh::torus(outer - tube, tube, 24)
            }
            ShapeKind::Cylinder => {
                // Axis: the odd edge out.
                let (axis, d, len) = if (a - b).abs() < 1e-4 {
                    (2, a, c)
                } else if (b - c).abs() < 1e-4 {
                    (0, b, a)
                } else {
                    (1, a.max(c), b)
                };
                let cyl = Mesh::cylinder(0.5 * d, len, 20);
                rotate_axis_z_to(cyl, axis)
            }
            ShapeKind::Brush => {
                // Handle along x (60 % of the length), head at the +x end.
                let handle_len = 0.6 * a;
                let mut m = Mesh::cuboid(Vector3::new(0.5 * handle_len, 0.2 * b, 0.2 * c)).translate(Vector3::new(
                    -0.5 * a + 0.5 * handle_len,
                    0.0,
                    -0.3 * c,
                ));
                let head = Mesh::cuboid(Vector3::new(0.5 * (a - handle_len), 0.5 * b, 0.5 * c))
                    .translate(Vector3::new(0.5 * a - 0.5 * (a - handle_len), 0.0, 0.0));
                m.append(&head);
                m
            }
        }
    }
}

/// Distance from `p` to the triangle `abc`.
pub fn point_triangle_distance(p: Point3<f64>, a: Point3<f64>, b: Point3<f64>, c: Point3<f64>) -> f64 {
    let n = (b - a).cross(&(c - a));
    let nn = n.norm();
    if nn > 1e-15 {
        let n = n / nn;
        let q = p - n * n.dot(&(p - a));
        if [(a, b), (b, c), (c, a)].iter().all(|(u, v)| (v - u).cross(&(q - u)).dot(&n) >= -1e-12) {
            return (p - q).norm();
        }
    }
    let seg = |u: Point3<f64>, v: Point3<f64>| {
        let d = v - u;
        let t = ((p - u).dot(&d) / d.norm_squared().max(1e-30)).clamp(0.0, 1.0);
        (p - (u + d * t)).norm()
    };
    seg(a, b).min(seg(b, c)).min(seg(c, a))
}

impl Mesh {
    /// Distance from a world point to the mesh surface placed at
    /// `world_from_object` (brute force over the triangles).
    pub fn distance_to(&self, world_from_object: &nalgebra::Isometry3<f64>, p_world: Point3<f64>) -> f64 {
        let p = world_from_object.inverse() * p_world;
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize].cast::<f64>());
                point_triangle_distance(p, a, b, c)
            })
            .fold(f64::INFINITY, f64::min)
    }
}

/// Rotates a mesh built around z so that its axis becomes `axis` (0 = x, 1 = y).
fn rotate_axis_z_to(mut m: Mesh, axis: usize) -> Mesh {
    let map = |v: [f32; 3]| match axis {
        0 => [v[2], v[0], v[1]],
        1 => [v[1], v[2], v[0]],
        _ => v,
    };
    for p in &mut m.positions {
        let q = map([p.x, p.y, p.z]);
        *p = Point3::new(q[0], q[1], q[2]);
    }
    for n in &mut m.normals {
        let q = map([n.x, n.y, n.z]);
        *n = Vector3::new(q[0], q[1], q[2]);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objects::APC2016_CLASSES;

    #[test]
    fn class_meshes_fit_their_bounding_boxes() {
        for c in &APC2016_CLASSES {
            let m = Mesh::for_class(c);
            let (lo, hi) = m.bounds();
            let ext = hi - lo;
            let mut want = c.size_cm.map(|v| v * 0.01);
            let mut got = [ext.x, ext.y, ext.z];
            want.sort_by(f32::total_cmp);
            got.sort_by(f32::total_cmp);
            for k in 0..3 {
                assert!(got[k] <= want[k] + 1e-4, "{}: {got:?} vs {want:?}", c.name);
                assert!(got[k] >= 0.5 * want[k], "{}: {got:?} vs {want:?}", c.name);
            }
            assert!(m.triangles.iter().flatten().all(|&i| (i as usize) < m.positions.len()));
        }
    }

    #[test]
    fn cuboid_faces_point_outwards() {
        let m = Mesh::cuboid(Vector3::new(0.1, 0.2, 0.3));
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let n = (b - a).cross(&(c - a));
            let centre = (a.coords + b.coords + c.coords) / 3.0;
            assert!(n.dot(&centre) > 0.0);
        }
    }
}
