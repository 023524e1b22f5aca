//! The training methods (`tasks.source`, `tacl train --method`); the task
//! source each one builds is in the `sources` module.

use serde::{Deserialize, Serialize};

use crate::error::{Result, TrainError};

/// Where a run's training trajectories come from.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
pub enum Method {
    /// Uniformly random feasible trajectories (RandST).
    #[default]
    #[serde(rename = "randst")]
    Randst,
    /// The trajectories of a file, drawn at random.
    #[serde(rename = "file")]
    File,
    /// The curriculum with the paper's CVAE evaluator.
    #[serde(rename = "tacl")]
    Tacl,
    /// The curriculum's ablation without the CVAE.
    #[serde(rename = "tacl-nocvae")]
    TaclNoCvae,
    /// HCL-E, the Extreme Parkour level rule on map-hcl's trajectories.
    #[serde(rename = "hcl")]
    Hcl,
}

impl Method {
    /// Every method, in the order the docs list them.
    pub const ALL: [Method; 5] = [
        Method::Randst,
        Method::File,
        Method::Tacl,
        Method::TaclNoCvae,
        Method::Hcl,
    ];

    /// The name in configurations, logs and folder names.
    pub fn name(self) -> &'static str {
        match self {
            Method::Randst => "randst",
            Method::File => "file",
            Method::Tacl => "tacl",
            Method::TaclNoCvae => "tacl-nocvae",
            Method::Hcl => "hcl",
        }
    }

    /// The method named `name`; the error names the field and the choices.
    pub fn parse(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                TrainError::config(
                    "tasks.source",
                    format!("{name} is outside the range {{randst, file, tacl, tacl-nocvae, hcl}}"),
                )
            })
    }

    /// TACL or its ablation: the methods with an evaluator and update records.
    pub fn is_tacl(self) -> bool {
        matches!(self, Method::Tacl | Method::TaclNoCvae)
    }

    /// Whether the method's evaluator is the CVAE (false for the ablation).
    pub fn cvae(self) -> bool {
        self == Method::Tacl
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
