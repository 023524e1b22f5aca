//! Rays against the robot's own geoms (spheres, capsules, cylinders, boxes),
//! so that a leg swinging into the camera's view appears in the image as it
//! would in a rendered one. Poses come from `MjData` (`geom_xpos`,
//! `geom_xmat`, as `mj_ray` reads them).

use mujoco_rs::prelude::{MjData, MjModel, MjtGeomBase};

/// One primitive in world coordinates.
#[derive(Clone, Copy, Debug)]
pub struct Primitive {
    /// MuJoCo's geom type.
    pub kind: Kind,
    /// Centre, world m.
    pub pos: [f32; 3],
    /// Rotation, row-major, columns are the geom's axes in world.
    pub mat: [f32; 9],
    /// MuJoCo's size parameters.
    pub size: [f32; 3],
    /// Radius of a sphere around it (culling).
    pub bound_m: f32,
}

/// Primitive shapes the Go2 uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `size[0]` radius.
    Sphere,
    /// `size[0]` radius, `size[1]` half length along local z.
    Capsule,
    /// `size[0]` radius, `size[1]` half length along local z.
    Cylinder,
    /// Half extents.
    Box,
}

/// The robot geoms a camera can see: every geom of a body other than the
/// world and `exclude_body` (the body the camera is mounted in) of a type in
/// [`Kind`], whose poses are refreshed from data by [`RobotGeoms::update`].
#[derive(Clone, Debug, Default)]
pub struct RobotGeoms {
    ids: Vec<usize>,
    /// Their current poses.
    pub prims: Vec<Primitive>,
}

impl RobotGeoms {
    /// The geoms of `model` outside `exclude_body`.
    pub fn new(model: &MjModel, exclude_body: usize) -> Self {
        let (ty, body, size) = (model.geom_type(), model.geom_bodyid(), model.geom_size());
        let mut ids = Vec::new();
        let mut prims = Vec::new();
        for g in 0..ty.len() {
            let b = body[g] as usize;
            let kind = match ty[g] {
                MjtGeomBase::mjGEOM_SPHERE => Kind::Sphere,
                MjtGeomBase::mjGEOM_CAPSULE => Kind::Capsule,
                MjtGeomBase::mjGEOM_CYLINDER => Kind::Cylinder,
                MjtGeomBase::mjGEOM_BOX => Kind::Box,
                _ => continue,
            };
            if b == 0 || b == exclude_body {
                continue;
            }
            let s = size[g].map(|x| x as f32);
            let bound_m = match kind {
                Kind::Sphere => s[0],
                Kind::Capsule => s[0] + s[1],
                Kind::Cylinder => s[0].hypot(s[1]),
                Kind::Box => (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt(),
            };
            ids.push(g);
            prims.push(Primitive {
                kind,
                pos: [0.0; 3],
                mat: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                size: s,
                bound_m,
            });
        }
        Self { ids, prims }
    }

    /// Reads the geoms' world poses from `data`.
    pub fn update(&mut self, data: &MjData<std::sync::Arc<MjModel>>) {
        let (xp, xm) = (data.geom_xpos(), data.geom_xmat());
        for (p, &g) in self.prims.iter_mut().zip(&self.ids) {
            p.pos = xp[g].map(|x| x as f32);
            p.mat = xm[g].map(|x| x as f32);
        }
    }

    /// Nearest hit of the ray (`dir` unit) within `max_t` among the
    /// primitives whose bounding sphere it passes near; `None` if none.
    pub fn ray(&self, origin: [f32; 3], dir: [f32; 3], max_t: f32) -> Option<f32> {
        self.ray_among(&self.prims, origin, dir, max_t)
    }

    /// The primitives whose bounding spheres reach into a view from `pos`
    /// along the unit axes `axes` (forward, left, up), within `far_m` and the
    /// half-angle tangents `tan_h`, `tan_v`: the only ones a frame's rays
    /// need to test.
    pub fn in_view(
        &self,
        pos: [f32; 3],
        axes: [[f32; 3]; 3],
        far_m: f32,
        tan_h: f32,
        tan_v: f32,
    ) -> Vec<Primitive> {
        let (sh, sv) = ((1.0 + tan_h * tan_h).sqrt(), (1.0 + tan_v * tan_v).sqrt());
        self.prims
            .iter()
            .filter(|p| {
                let c = sub(p.pos, pos);
                let (x, y, z) = (dot(c, axes[0]), dot(c, axes[1]), dot(c, axes[2]));
                let r = p.bound_m;
                x + r > 0.0
                    && x - r < far_m * sh * sv
                    && y.abs() - r * sh <= x * tan_h
                    && z.abs() - r * sv <= x * tan_v
            })
            .copied()
            .collect()
    }

    /// [`Self::ray`] over `prims` only.
    pub fn ray_among(
        &self,
        prims: &[Primitive],
        origin: [f32; 3],
        dir: [f32; 3],
        max_t: f32,
    ) -> Option<f32> {
        let mut best: Option<f32> = None;
        for p in prims {
            let d = sub(p.pos, origin);
            let along = dot(d, dir);
            let off2 = dot(d, d) - along * along;
            if off2 > p.bound_m * p.bound_m || along + p.bound_m < 0.0 || along - p.bound_m > max_t
            {
                continue;
            }
            if let Some(t) = ray_primitive(p, origin, dir)
                && t <= max_t
                && best.is_none_or(|b| t < b)
            {
                best = Some(t);
            }
        }
        best
    }
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `v` in the geom's frame (`mat` transposed times `v`).
fn to_local(mat: &[f32; 9], v: [f32; 3]) -> [f32; 3] {
    [
        mat[0] * v[0] + mat[3] * v[1] + mat[6] * v[2],
        mat[1] * v[0] + mat[4] * v[1] + mat[7] * v[2],
        mat[2] * v[0] + mat[5] * v[1] + mat[8] * v[2],
    ]
}

/// Smallest root t >= 0 of a t^2 + 2 b t + c = 0, both roots when asked.
fn quad(a: f32, b: f32, c: f32) -> Option<(f32, f32)> {
    let det = b * b - a * c;
    if det < 0.0 || a <= 0.0 {
        return None;
    }
    let s = det.sqrt();
    Some(((-b - s) / a, (-b + s) / a))
}

fn first_nonneg((x0, x1): (f32, f32)) -> Option<f32> {
    if x0 >= 0.0 {
        Some(x0)
    } else if x1 >= 0.0 {
        Some(x1)
    } else {
        None
    }
}

/// Distance to the primitive's surface along the ray, from outside or inside.
fn ray_primitive(p: &Primitive, origin: [f32; 3], dir: [f32; 3]) -> Option<f32> {
    let lp = to_local(&p.mat, sub(origin, p.pos));
    let lv = to_local(&p.mat, dir);
    let s = p.size;
    match p.kind {
        Kind::Sphere => first_nonneg(quad(dot(lv, lv), dot(lv, lp), dot(lp, lp) - s[0] * s[0])?),
        Kind::Box => {
            let mut best: Option<f32> = None;
            for i in 0..3 {
                if lv[i].abs() < 1e-12 {
                    continue;
                }
                for side in [-1.0f32, 1.0] {
                    let t = (side * s[i] - lp[i]) / lv[i];
                    if t < 0.0 {
                        continue;
                    }
                    let (j, k) = ((i + 1) % 3, (i + 2) % 3);
                    let (a, b) = (lp[j] + t * lv[j], lp[k] + t * lv[k]);
                    if a.abs() <= s[j] && b.abs() <= s[k] && best.is_none_or(|x| t < x) {
                        best = Some(t);
                    }
                }
            }
            best
        }
        Kind::Cylinder | Kind::Capsule => {
            let (r, h) = (s[0], s[1]);
            let mut best: Option<f32> = None;
            let mut take = |t: f32| {
                if t >= 0.0 && best.is_none_or(|x| t < x) {
                    best = Some(t);
                }
            };
            // The round side between the ends.
            let a = lv[0] * lv[0] + lv[1] * lv[1];
            if let Some((x0, x1)) = quad(
                a,
                lv[0] * lp[0] + lv[1] * lp[1],
                lp[0] * lp[0] + lp[1] * lp[1] - r * r,
            ) {
                for t in [x0, x1] {
                    if (lp[2] + t * lv[2]).abs() <= h {
                        take(t);
                    }
                }
            }
            if p.kind == Kind::Cylinder {
                // Flat ends.
                if lv[2].abs() > 1e-12 {
                    for side in [-1.0f32, 1.0] {
                        let t = (side * h - lp[2]) / lv[2];
                        let (u, v) = (lp[0] + t * lv[0], lp[1] + t * lv[1]);
                        if u * u + v * v <= r * r {
                            take(t);
                        }
                    }
                }
            } else {
                // Hemispherical caps.
                for side in [-1.0f32, 1.0] {
                    let c = [lp[0], lp[1], lp[2] - side * h];
                    if let Some((x0, x1)) = quad(dot(lv, lv), dot(lv, c), dot(c, c) - r * r) {
                        for t in [x0, x1] {
                            if side * (lp[2] + t * lv[2]) >= h {
                                take(t);
                            }
                        }
                    }
                }
            }
            best
        }
    }
}
