//! Environment configuration (TOML). Every default is the Extreme Parkour
//! teacher's value (Extreme Parkour's `legged_robot_config.py`)
//! unless its comment says otherwise; deviations from the reference are flags
//! whose default is the reference's behaviour.

use serde::{Deserialize, Serialize};

mod validate;

/// The whole environment configuration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvConfig {
    /// Actuation (section 2.2).
    pub control: ControlConfig,
    /// Episodes, resets and commands (sections 2.1, 2.6, 2.10).
    pub episode: EpisodeConfig,
    /// Waypoints and heading (section 2.5).
    pub goals: GoalConfig,
    /// Failure terminations (section 2.8).
    pub termination: TerminationConfig,
    /// Reward scales (section 2.9).
    pub rewards: RewardConfig,
    /// Domain randomisation (section 2.7).
    pub randomization: RandomizationConfig,
    /// Segment labels for the curriculum.
    pub segments: SegmentConfig,
    /// MuJoCo solver and contact settings.
    pub physics: PhysicsConfig,
}

/// PD position control around the default pose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    /// Proportional gain, N m / rad. Range (0, 500].
    pub kp: f64,
    /// Derivative gain, N m s / rad. Range [0, 50].
    pub kd: f64,
    /// Joint target = default + action_scale * action, rad. Range (0, 2].
    pub action_scale: f64,
    /// Raw actions are clipped to +-clip_actions (reference 1.2 / 0.25 = 4.8). Range (0, 100].
    pub clip_actions: f64,
    /// Physics steps per policy step. Range [1, 50].
    pub decimation: usize,
    /// Physics time step, s. Range (0, 0.05].
    pub dt_s: f64,
    /// Default joint angles in policy order FR, FL, RR, RL x (hip, thigh, calf), rad.
    pub default_joint_rad: [f64; 12],
    /// Policy steps of action delay (reference: 0, then 1 after 8000 iterations). Range [0, 7].
    pub action_delay_steps: usize,
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            kp: 40.0,
            kd: 1.0,
            action_scale: 0.25,
            clip_actions: 1.2 / 0.25,
            decimation: 4,
            dt_s: 0.005,
            // Extreme Parkour's A1 defaults, which suit the Go2's ranges too.
            default_joint_rad: [
                -0.1, 0.8, -1.5, 0.1, 0.8, -1.5, -0.1, 1.0, -1.5, 0.1, 1.0, -1.5,
            ],
            action_delay_steps: 0,
        }
    }
}

/// Episodes, resets and commands.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeConfig {
    /// Episode length, s (1000 policy steps). Range (0, 3600].
    pub episode_length_s: f64,
    /// Base spawn height above the highest terrain within 0.3 m of the start, m.
    /// Range (0, 2].
    pub spawn_height_m: f64,
    /// Reset joint angles are default + U(lo, hi) per joint, rad (reference [0, 0.9]).
    pub reset_joint_offset_rad: [f64; 2],
    /// Clamp reset joint angles to the joint ranges. The reference does not say
    /// how PhysX resolves angles outside the limits (its quirk 7.7); false keeps
    /// them as drawn.
    pub clamp_reset_to_joint_range: bool,
    /// Commanded forward speed range, m/s.
    pub lin_vel_x_mps: [f64; 2],
    /// Commands are resampled every this many seconds of an episode. Range (0, 3600].
    pub command_resample_s: f64,
    /// Start episodes at a random step in [0, episode length) on the first reset
    /// (reference `init_at_random_ep_len`).
    pub init_at_random_episode_length: bool,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            episode_length_s: 20.0,
            spawn_height_m: 0.42,
            reset_joint_offset_rad: [0.0, 0.9],
            clamp_reset_to_joint_range: true,
            lin_vel_x_mps: [0.3, 0.8],
            command_resample_s: 6.0,
            init_at_random_episode_length: false,
        }
    }
}

/// Waypoint tracking.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GoalConfig {
    /// A goal counts once the base is within this xy distance, m. Range (0, 5].
    pub reach_radius_m: f64,
    /// ... for more than this many policy steps. Range [0, 1000].
    pub reach_delay_steps: u32,
    /// Reset the reach timer when the base leaves the radius (the reference
    /// does not, quirk 7.9).
    pub reset_timer_on_leave: bool,
    /// Wrap yaw errors to [-pi, pi] (the reference does not, quirk 7.1).
    pub wrap_yaw: bool,
    /// Policy steps between refreshes of the heading observations and the height scan. Range [1, 100].
    pub refresh_steps: u32,
}

impl Default for GoalConfig {
    fn default() -> Self {
        Self {
            reach_radius_m: 0.2,
            reach_delay_steps: 5,
            reset_timer_on_leave: false,
            wrap_yaw: false,
            refresh_steps: 5,
        }
    }
}

/// Failure terminations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerminationConfig {
    /// Roll beyond which the robot has fallen, rad.
    pub max_roll_rad: f64,
    /// Pitch beyond which the robot has fallen, rad.
    pub max_pitch_rad: f64,
    /// Fallen into a pit: base lower than this below the map's reference ground
    /// (its median height; 0 on both built-in maps, as the reference's z < -0.25), m.
    pub fall_depth_m: f64,
}

impl Default for TerminationConfig {
    fn default() -> Self {
        Self {
            max_roll_rad: 1.5,
            max_pitch_rad: 1.5,
            fall_depth_m: 0.25,
        }
    }
}

/// Reward scales (multiplied by the policy dt at start-up, as the reference).
/// Each scale: range [-10^4, 10^4].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// Velocity towards the current goal, capped at the command.
    pub tracking_goal_vel: f64,
    /// exp(-|yaw error|).
    pub tracking_yaw: f64,
    /// Vertical base velocity squared.
    pub lin_vel_z: f64,
    /// Roll and pitch rates squared.
    pub ang_vel_xy: f64,
    /// Projected gravity xy squared (only on the reference's flat class; 0 here).
    pub orientation: f64,
    /// Joint accelerations squared.
    pub dof_acc: f64,
    /// Thigh, calf and base bodies in contact.
    pub collision: f64,
    /// L2 norm of the action change.
    pub action_rate: f64,
    /// Torque change squared.
    pub delta_torques: f64,
    /// Torques squared.
    pub torques: f64,
    /// Hip angles away from default, squared.
    pub hip_pos: f64,
    /// All joint angles away from default, squared.
    pub dof_error: f64,
    /// A foot with horizontal force above 4x its vertical force.
    pub feet_stumble: f64,
    /// Feet in contact on a cliff edge.
    pub feet_edge: f64,
    /// Clip the total reward at 0 from below (reference `only_positive_rewards`).
    pub only_positive_rewards: bool,
    /// `feet_edge` applies above this terrain level (reference: 3). Tasks without
    /// a level (any map other than map-hcl) are always penalised.
    pub feet_edge_min_level: u32,
}

impl RewardConfig {
    /// Every scale with its field name, in the order of the reward terms
    /// (`rewards::TERMS`; a test holds the two together).
    pub fn named_scales(&self) -> [(&'static str, f64); 14] {
        [
            ("tracking_goal_vel", self.tracking_goal_vel),
            ("tracking_yaw", self.tracking_yaw),
            ("lin_vel_z", self.lin_vel_z),
            ("ang_vel_xy", self.ang_vel_xy),
            ("orientation", self.orientation),
            ("dof_acc", self.dof_acc),
            ("collision", self.collision),
            ("action_rate", self.action_rate),
            ("delta_torques", self.delta_torques),
            ("torques", self.torques),
            ("hip_pos", self.hip_pos),
            ("dof_error", self.dof_error),
            ("feet_stumble", self.feet_stumble),
            ("feet_edge", self.feet_edge),
        ]
    }
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            tracking_goal_vel: 1.5,
            tracking_yaw: 0.5,
            lin_vel_z: -1.0,
            ang_vel_xy: -0.05,
            orientation: -1.0,
            dof_acc: -2.5e-7,
            collision: -10.0,
            action_rate: -0.1,
            delta_torques: -1.0e-7,
            torques: -1.0e-5,
            hip_pos: -0.5,
            dof_error: -0.04,
            feet_stumble: -1.0,
            feet_edge: -1.0,
            only_positive_rewards: true,
            feet_edge_min_level: 3,
        }
    }
}

/// Domain randomisation, each part switchable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomizationConfig {
    /// Randomise the robot's friction coefficient.
    pub friction: bool,
    /// Friction range.
    pub friction_range: [f64; 2],
    /// Add mass to the base.
    pub added_mass: bool,
    /// Added mass range, kg.
    pub added_mass_kg: [f64; 2],
    /// Offset the base centre of mass (each axis independently).
    pub com_offset: bool,
    /// Offset range per axis, m.
    pub com_offset_m: [f64; 2],
    /// Scale Kp and Kd per environment and joint.
    pub motor_strength: bool,
    /// Motor strength range.
    pub motor_strength_range: [f64; 2],
    /// Push every environment now and then.
    pub push: bool,
    /// Interval between pushes, s. Range (0, 10^6].
    pub push_interval_s: f64,
    /// Pushes set the base xy velocity to U(-v, v), m/s.
    pub push_max_vel_mps: f64,
    /// Friction, mass and centre of mass live in the MuJoCo model, which all
    /// environments of a model share. Environments are spread over this many
    /// model copies, each with its own draw (the reference draws friction from
    /// 64 buckets too). Range [1, 256].
    pub model_buckets: usize,
}

impl Default for RandomizationConfig {
    fn default() -> Self {
        Self {
            friction: true,
            friction_range: [0.6, 2.0],
            added_mass: true,
            added_mass_kg: [0.0, 3.0],
            com_offset: true,
            com_offset_m: [-0.2, 0.2],
            motor_strength: true,
            motor_strength_range: [0.8, 1.2],
            push: true,
            push_interval_s: 8.0,
            push_max_vel_mps: 0.5,
            model_buckets: 8,
        }
    }
}

impl RandomizationConfig {
    /// No randomisation at all (tests, evaluation of the nominal robot).
    pub fn off() -> Self {
        Self {
            friction: false,
            added_mass: false,
            com_offset: false,
            motor_strength: false,
            push: false,
            model_buckets: 1,
            ..Self::default()
        }
    }
}

/// Segment labels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SegmentConfig {
    /// Tolerance eps of the time limit T_i = l_i / v + eps, s: the goal must be
    /// held for 0.1 s and the robot must turn and accelerate. Range [0, 60].
    pub time_tolerance_s: f64,
}

impl Default for SegmentConfig {
    fn default() -> Self {
        Self {
            time_tolerance_s: 1.0,
        }
    }
}

/// Which robot geoms can touch the terrain (their `conaffinity`; the robot
/// never touches itself).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum TerrainContacts {
    /// Every robot geom, as the MJCF has them (the previous behaviour).
    #[default]
    #[serde(rename = "all")]
    All,
    /// Feet, calves, thighs and base (the geoms of bodies named `*hip*` off):
    /// what a hurdle, a step edge or a fall hits on the real robot; the hip
    /// cylinders sit at the base's sides and are not penalised.
    #[serde(rename = "no-hips")]
    NoHips,
    /// The feet only, as EnvPool's and MuJoCo Playground's Go1 joystick
    /// tasks: for speed comparisons, not for terrain with obstacles (a
    /// hurdle passes through the legs and the body).
    #[serde(rename = "feet")]
    Feet,
}

/// MuJoCo's solver and contact settings. Left out, the robot MJCF's own
/// `<option>` holds (the built-in Go2: `iterations="4" ls_iterations="10"`,
/// every geom colliding); MuJoCo Menagerie's `go2_mjx.xml` runs 1 and 5 with
/// feet-only collisions for MJX.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsConfig {
    /// Newton solver iterations per physics step (`mjOption.iterations`;
    /// Newton averages under 2 here, so this is a cap); the MJCF's when
    /// unset. Range [1, 1000].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub solver_iterations: Option<usize>,
    /// Line-search iterations per solver iteration (`mjOption.ls_iterations`);
    /// the MJCF's when unset. Range [1, 1000].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ls_iterations: Option<usize>,
    /// Robot geoms that collide with the terrain.
    pub terrain_contacts: TerrainContacts,
}

impl EnvConfig {
    /// Policy time step, s.
    pub fn policy_dt_s(&self) -> f64 {
        self.control.dt_s * self.control.decimation as f64
    }

    /// Episode length in policy steps (reference: ceil(20 / 0.02) = 1000).
    pub fn max_episode_steps(&self) -> u32 {
        (self.episode.episode_length_s / self.policy_dt_s()).ceil() as u32
    }
}
