//! The robot model and the terrain it stands on: one MuJoCo model per map,
//! compiled once and shared by every environment (copied per randomisation
//! bucket, see [`crate::config::RandomizationConfig::model_buckets`]).

use std::path::Path;
use std::sync::Arc;

use mujoco_rs::prelude::{MjData, MjModel, MjtObjBase};
use rand::Rng;
use tacl_terrain::HeightMap;

use crate::config::{PhysicsConfig, RandomizationConfig, TerrainContacts};
use crate::error::{Result, SimError};

/// The Go2 MJCF written for tacl (primitive collision geometry).
pub const GO2_MJCF: &str = include_str!("../assets/go2.xml");

/// Legs in policy order (the Unitree SDK order of Extreme Parkour).
pub const LEGS: [&str; 4] = ["FR", "FL", "RR", "RL"];
/// Joints of a leg, in policy order.
pub const LEG_JOINTS: [&str; 3] = ["hip", "thigh", "calf"];
/// Number of actuated joints.
pub const NUM_JOINTS: usize = 12;
/// Name of the terrain geom the environment adds.
pub const TERRAIN_GEOM: &str = "tacl_terrain";

/// Joint name `<leg>_<joint>_joint` of policy index `i`.
pub fn joint_name(i: usize) -> String {
    format!("{}_{}_joint", LEGS[i / 3], LEG_JOINTS[i % 3])
}

/// Foot geom name `<leg>_foot` of foot `k`.
pub fn foot_name(k: usize) -> String {
    format!("{}_foot", LEGS[k])
}

/// An MJCF robot description: the built-in Go2 or a user's file with the same
/// joint (`FR_hip_joint` ... `RL_calf_joint`), foot geom (`FR_foot` ...) and
/// base body (`base`, with a free joint) names, and one motor per joint.
#[derive(Clone, Debug)]
pub struct RobotSpec {
    /// MJCF text.
    pub mjcf: String,
    /// Where it came from, for messages.
    pub source_name: String,
}

impl RobotSpec {
    /// The built-in Go2.
    pub fn go2() -> Self {
        Self {
            mjcf: GO2_MJCF.to_string(),
            source_name: "built-in Go2".into(),
        }
    }

    /// A user's MJCF file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let mjcf = std::fs::read_to_string(path).map_err(|e| SimError::File {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        Ok(Self {
            mjcf,
            source_name: path.display().to_string(),
        })
    }
}

/// Indices into the compiled model, the same in every bucket.
#[derive(Clone, Debug)]
pub struct Layout {
    /// qpos address of each policy joint.
    pub qpos_adr: [usize; NUM_JOINTS],
    /// qvel address of each policy joint.
    pub dof_adr: [usize; NUM_JOINTS],
    /// Actuator of each policy joint.
    pub actuator: [usize; NUM_JOINTS],
    /// Torque limit of each policy joint, N m (the motor's control range).
    pub torque_limit: [f64; NUM_JOINTS],
    /// Joint range of each policy joint, rad.
    pub joint_range: [[f64; 2]; NUM_JOINTS],
    /// Foot geoms in policy order.
    pub foot_geom: [usize; 4],
    /// qpos address of the base free joint.
    pub root_qpos: usize,
    /// qvel address of the base free joint.
    pub root_dof: usize,
    /// Base body.
    pub base_body: usize,
    /// Per geom: index of its penalised body (base, thighs, calves: 0..9), or -1.
    pub geom_penalised: Vec<i8>,
    /// Per geom: foot index 0..4, or -1.
    pub geom_foot: Vec<i8>,
    /// Number of penalised bodies (the reference's 9).
    pub num_penalised: usize,
    /// The terrain geom.
    pub terrain_geom: usize,
    /// Robot mass in the compiled model, kg.
    pub nominal_mass_kg: f64,
}

/// Domain-randomisation draw of one model bucket.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BucketParams {
    /// Friction coefficient of every robot geom.
    pub friction: f64,
    /// Mass added to the base, kg.
    pub added_mass_kg: f64,
    /// Offset of the base centre of mass, m.
    pub com_offset_m: [f64; 3],
}

/// The compiled robot-on-terrain model(s).
pub struct TerrainModel {
    /// One model per randomisation bucket.
    pub models: Vec<Arc<MjModel>>,
    /// Each bucket's draw.
    pub buckets: Vec<BucketParams>,
    /// Indices shared by all buckets.
    pub layout: Layout,
    /// Reference ground of the map (median height), m.
    pub ground_level_m: f32,
}

/// Largest height map accepted as terrain, samples.
pub const MAX_TERRAIN_SAMPLES: usize = 50_000_000;

/// Name of the height field's texture and material in a [`render_model`].
pub const TERRAIN_SHADE: &str = "tacl_terrain_shade";

/// The MJCF of `robot` on `map`; with `shade` (width, height in pixels), the
/// height field also carries a 2-D texture [`TERRAIN_SHADE`].
fn terrain_xml(
    robot: &str,
    map: &HeightMap,
    shade: Option<(usize, usize)>,
) -> Result<(String, f32, f32)> {
    let (lo, hi) = map.range_m();
    let elev = (hi - lo).max(1e-3);
    let [ex, ey] = map.extent_m();
    let [ox, oy] = map.origin_m();
    // Drawing only: the texture, a sky, a light from above and a brighter
    // headlight (the robot's MJCF has none of its own).
    let (texture, material, light) = match shade {
        Some((w, h)) => (
            format!(
                "<texture name=\"{TERRAIN_SHADE}\" type=\"2d\" builtin=\"flat\" width=\"{w}\" \
                 height=\"{h}\" rgb1=\"0.5 0.5 0.5\"/><material name=\"{TERRAIN_SHADE}\" \
                 texture=\"{TERRAIN_SHADE}\" texrepeat=\"1 1\" specular=\"0.1\"/>\
                 <texture type=\"skybox\" builtin=\"gradient\" rgb1=\"0.55 0.7 0.85\" \
                 rgb2=\"0.1 0.15 0.25\" width=\"256\" height=\"1536\"/>"
            ),
            format!(" material=\"{TERRAIN_SHADE}\""),
            "<light directional=\"true\" pos=\"0 0 10\" dir=\"0.3 0.3 -1\" diffuse=\"0.5 0.5 0.5\" \
             castshadow=\"false\"/>"
                .to_string(),
        ),
        None => (String::new(), String::new(), String::new()),
    };
    let visual = if shade.is_some() {
        "<visual><headlight ambient=\"0.35 0.35 0.35\" diffuse=\"0.5 0.5 0.5\"/></visual>"
    } else {
        ""
    };
    let asset = format!(
        "<asset><hfield name=\"{TERRAIN_GEOM}\" nrow=\"{}\" ncol=\"{}\" size=\"{} {} {} 1.0\"/>{texture}</asset>",
        map.ny(),
        map.nx(),
        ex / 2.0,
        ey / 2.0,
        elev
    );
    let geom = format!(
        "<geom name=\"{TERRAIN_GEOM}\" type=\"hfield\" hfield=\"{TERRAIN_GEOM}\" pos=\"{} {} {}\" \
         contype=\"1\" conaffinity=\"0\" condim=\"3\" friction=\"1.0 0.005 0.0001\"{material}/>",
        ox + ex / 2.0,
        oy + ey / 2.0,
        lo
    );
    let wb = robot.find("<worldbody>").ok_or_else(|| SimError::Model {
        source_name: String::new(),
        reason: "no <worldbody> element".into(),
    })?;
    let end = robot.rfind("</mujoco>").ok_or_else(|| SimError::Model {
        source_name: String::new(),
        reason: "no closing </mujoco>".into(),
    })?;
    let mut xml = String::with_capacity(robot.len() + 512);
    xml.push_str(&robot[..wb + "<worldbody>".len()]);
    xml.push_str(&geom);
    xml.push_str(&light);
    xml.push_str(&robot[wb + "<worldbody>".len()..end]);
    xml.push_str(&asset);
    xml.push_str(visual);
    xml.push_str(&robot[end..]);
    Ok((xml, lo, elev))
}

fn resolve_layout(model: &MjModel, source: &str) -> Result<Layout> {
    let err = |reason: String| SimError::Model {
        source_name: source.to_string(),
        reason,
    };
    let mut qpos_adr = [0; NUM_JOINTS];
    let mut dof_adr = [0; NUM_JOINTS];
    let mut joint_range = [[0.0; 2]; NUM_JOINTS];
    let mut joint_ids = [0usize; NUM_JOINTS];
    for i in 0..NUM_JOINTS {
        let name = joint_name(i);
        let j = model
            .name_to_id(MjtObjBase::mjOBJ_JOINT, &name)
            .ok_or_else(|| err(format!("joint `{name}` not found (expected FR/FL/RR/RL x hip/thigh/calf `_joint` names)")))?;
        joint_ids[i] = j;
        qpos_adr[i] = model.jnt_qposadr()[j] as usize;
        dof_adr[i] = model.jnt_dofadr()[j] as usize;
        joint_range[i] = model.jnt_range()[j];
    }
    let mut actuator = [usize::MAX; NUM_JOINTS];
    let mut torque_limit = [0.0; NUM_JOINTS];
    let trn = model.actuator_trnid();
    let ctrlrange = model.actuator_ctrlrange();
    for a in 0..model.ffi().nu as usize {
        if let Some(i) = joint_ids.iter().position(|&j| j as i32 == trn[a][0]) {
            actuator[i] = a;
            torque_limit[i] = ctrlrange[a][1].abs().min(ctrlrange[a][0].abs());
        }
    }
    if let Some(i) = actuator.iter().position(|&a| a == usize::MAX) {
        return Err(err(format!("no actuator drives joint `{}`", joint_name(i))));
    }
    if let Some(i) = torque_limit
        .iter()
        .position(|&t| !(t > 0.0 && t.is_finite()))
    {
        return Err(err(format!(
            "actuator of `{}` needs a ctrlrange (its torque limit)",
            joint_name(i)
        )));
    }
    let mut foot_geom = [0; 4];
    for (k, g) in foot_geom.iter_mut().enumerate() {
        let name = foot_name(k);
        *g = model
            .name_to_id(MjtObjBase::mjOBJ_GEOM, &name)
            .ok_or_else(|| err(format!("foot geom `{name}` not found")))?;
    }
    let base_body = model
        .name_to_id(MjtObjBase::mjOBJ_BODY, "base")
        .ok_or_else(|| err("body `base` not found".into()))?;
    let root_joint = (0..model.ffi().njnt as usize)
        .find(|&j| {
            model.jnt_bodyid()[j] as usize == base_body
                && model.jnt_type()[j] == mujoco_rs::prelude::MjtJoint::mjJNT_FREE
        })
        .ok_or_else(|| err("body `base` has no free joint".into()))?;
    let terrain_geom = model
        .name_to_id(MjtObjBase::mjOBJ_GEOM, TERRAIN_GEOM)
        .ok_or_else(|| err("terrain geom missing after injection".into()))?;

    // Penalised bodies: the base and every body named *thigh* or *calf*.
    let nbody = model.ffi().nbody as usize;
    let mut penalised_index = vec![-1i8; nbody];
    let mut num_penalised = 0;
    for (b, slot) in penalised_index.iter_mut().enumerate() {
        let name = model
            .id_to_name(MjtObjBase::mjOBJ_BODY, b)
            .unwrap_or_default();
        if b == base_body || name.contains("thigh") || name.contains("calf") {
            *slot = num_penalised as i8;
            num_penalised += 1;
        }
    }
    let ngeom = model.ffi().ngeom as usize;
    let gb = model.geom_bodyid();
    let mut geom_penalised = vec![-1i8; ngeom];
    let mut geom_foot = vec![-1i8; ngeom];
    for g in 0..ngeom {
        if let Some(k) = foot_geom.iter().position(|&f| f == g) {
            geom_foot[g] = k as i8;
        } else if g != terrain_geom {
            geom_penalised[g] = penalised_index[gb[g] as usize];
        }
    }
    let nominal_mass_kg = model.body_mass().iter().sum();
    Ok(Layout {
        qpos_adr,
        dof_adr,
        actuator,
        torque_limit,
        joint_range,
        foot_geom,
        root_qpos: model.jnt_qposadr()[root_joint] as usize,
        root_dof: model.jnt_dofadr()[root_joint] as usize,
        base_body,
        geom_penalised,
        geom_foot,
        num_penalised,
        terrain_geom,
        nominal_mass_kg,
    })
}

/// Writes `physics` into the compiled model: the solver iterations it sets
/// (the MJCF's stay otherwise) and which robot geoms keep their contact
/// affinity with the terrain.
fn apply_physics(model: &mut MjModel, layout: &Layout, physics: &PhysicsConfig) {
    // SAFETY: plain numbers of the option struct; no pointer is touched.
    let opt = unsafe { &mut model.ffi_mut().opt };
    if let Some(n) = physics.solver_iterations {
        opt.iterations = n as i32;
    }
    if let Some(n) = physics.ls_iterations {
        opt.ls_iterations = n as i32;
    }
    if physics.terrain_contacts == TerrainContacts::All {
        return;
    }
    let nbody = model.ffi().nbody as usize;
    let hip: Vec<bool> = (0..nbody)
        .map(|b| {
            model
                .id_to_name(MjtObjBase::mjOBJ_BODY, b)
                .unwrap_or_default()
                .contains("hip")
        })
        .collect();
    let body = model.geom_bodyid().to_vec();
    for (g, aff) in model.geom_conaffinity_mut().iter_mut().enumerate() {
        if g == layout.terrain_geom {
            continue;
        }
        let off = match physics.terrain_contacts {
            TerrainContacts::All => false,
            TerrainContacts::NoHips => hip[body[g] as usize],
            TerrainContacts::Feet => layout.geom_foot[g] < 0,
        };
        if off {
            *aff = 0;
        }
    }
}

/// Compiles `robot` on `map` (optionally with the height field textured, see
/// [`terrain_xml`]) with the height field's samples filled in.
fn compile(robot: &RobotSpec, map: &HeightMap, shade: Option<(usize, usize)>) -> Result<MjModel> {
    if map.nx() * map.ny() > MAX_TERRAIN_SAMPLES {
        return Err(SimError::Terrain(format!(
            "{} x {} samples is more than the {MAX_TERRAIN_SAMPLES} a MuJoCo height field takes here",
            map.nx(),
            map.ny()
        )));
    }
    let [ex, ey] = map.extent_m();
    if ex < 1.0 || ey < 1.0 {
        return Err(SimError::Terrain(format!(
            "map of {ex} m x {ey} m is smaller than 1 m x 1 m"
        )));
    }
    let (lo, hi) = map.range_m();
    if hi - lo > 100.0 {
        return Err(SimError::Terrain(format!(
            "height range {lo}..{hi} m spans more than 100 m"
        )));
    }
    let (xml, lo, elev) = terrain_xml(&robot.mjcf, map, shade).map_err(|e| match e {
        SimError::Model { reason, .. } => SimError::Model {
            source_name: robot.source_name.clone(),
            reason,
        },
        other => other,
    })?;
    let mut model = MjModel::from_xml_string(&xml).map_err(|e| SimError::Model {
        source_name: robot.source_name.clone(),
        reason: format!("does not compile: {e}"),
    })?;
    for (dst, &h) in model.hfield_data_mut().iter_mut().zip(map.heights_m()) {
        *dst = (h - lo) / elev;
    }
    Ok(model)
}

/// `robot` on `map` for drawing: the model [`TerrainModel::build`] compiles
/// (same bodies, joints and `qpos` layout, default physics), with a
/// `width` x `height` RGB texture [`TERRAIN_SHADE`] on the height field for
/// the caller to fill before a renderer uploads it, and its layout. MuJoCo stretches a 2-D
/// texture once over a height field: column 0 at the map's -x edge, row 0 at
/// its +y edge.
pub fn render_model(
    robot: &RobotSpec,
    map: &HeightMap,
    width: usize,
    height: usize,
) -> Result<(MjModel, Layout)> {
    if !(1..=4096).contains(&width) || !(1..=4096).contains(&height) {
        return Err(SimError::Terrain(format!(
            "terrain texture of {width} x {height} pixels is outside [1, 4096] x [1, 4096]"
        )));
    }
    let model = compile(robot, map, Some((width, height)))?;
    let layout = resolve_layout(&model, &robot.source_name)?;
    Ok((model, layout))
}

impl TerrainModel {
    /// Compiles `robot` on `map` and makes the randomisation buckets.
    pub fn build(
        robot: &RobotSpec,
        map: &HeightMap,
        dr: &RandomizationConfig,
        physics: &PhysicsConfig,
        rng: &mut impl Rng,
    ) -> Result<Self> {
        let mut model = compile(robot, map, None)?;
        let layout = resolve_layout(&model, &robot.source_name)?;
        apply_physics(&mut model, &layout, physics);
        let base_mass = model.body_mass()[layout.base_body];
        let mut models = Vec::with_capacity(dr.model_buckets);
        let mut buckets = Vec::with_capacity(dr.model_buckets);
        for _ in 0..dr.model_buckets {
            let mut m = model.clone();
            let mut p = BucketParams {
                friction: 0.0,
                added_mass_kg: 0.0,
                com_offset_m: [0.0; 3],
            };
            if dr.friction {
                p.friction = rng.random_range(dr.friction_range[0]..=dr.friction_range[1]);
                for g in 0..m.ffi().ngeom as usize {
                    if g != layout.terrain_geom {
                        m.geom_friction_mut()[g][0] = p.friction;
                    }
                }
            } else {
                p.friction = m.geom_friction()[layout.foot_geom[0]][0];
            }
            if dr.added_mass {
                p.added_mass_kg = rng.random_range(dr.added_mass_kg[0]..=dr.added_mass_kg[1]);
                let scale = (base_mass + p.added_mass_kg) / base_mass;
                m.body_mass_mut()[layout.base_body] = base_mass + p.added_mass_kg;
                for v in m.body_inertia_mut()[layout.base_body].iter_mut() {
                    *v *= scale;
                }
            }
            if dr.com_offset {
                for (k, off) in p.com_offset_m.iter_mut().enumerate() {
                    *off = rng.random_range(dr.com_offset_m[0]..=dr.com_offset_m[1]);
                    m.body_ipos_mut()[layout.base_body][k] += *off;
                }
            }
            if dr.added_mass || dr.com_offset {
                let mut d = MjData::new(&mut m);
                d.set_const();
            }
            models.push(Arc::new(m));
            buckets.push(p);
        }
        Ok(Self {
            models,
            buckets,
            layout,
            ground_level_m: tacl_terrain::layers::median_height_m(map),
        })
    }
}
