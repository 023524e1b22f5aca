//! The teacher observation's sizes as tacl-sim lays them out (53 + 132 + 9 +
//! 29 + 10 x 53 = 753), for the learner's tests.

use tacl_learn::ObsLayout;

/// The teacher layout.
pub const TEACHER: ObsLayout = ObsLayout {
    n_proprio: 53,
    n_scan: 132,
    n_priv_explicit: 9,
    n_priv_latent: 29,
    history_len: 10,
};
