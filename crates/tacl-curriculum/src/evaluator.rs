//! The difficulty evaluator as the loop's sampler and an evaluation read it:
//! a model over the transition descriptors of a map, with the prior
//! correction of the last update applied to its probabilities.

use std::path::{Path, PathBuf};

use rand_chacha::ChaCha8Rng;
use tacl_descriptors::{DescriptorBatch, DescriptorConfig, SegmentRef, describe};
use tacl_terrain::HeightMap;
use tch::Device;

use crate::Result;
use crate::models::{
    CvaeEvaluator, DifficultyModel, FitStats, ModelConfig, NoCvaeEvaluator, shift_probabilities,
};
use crate::records::TaclState;
use crate::sampler::SegmentScorer;

/// A difficulty model with its descriptor geometry and prior correction.
pub struct Evaluator {
    model: Box<dyn DifficultyModel>,
    descriptors: tacl_descriptors::DescriptorConfig,
    shift: f32,
}

impl Evaluator {
    /// The untrained model of `model` over descriptors `d` on the CPU: the
    /// paper's CVAE when `cvae`, otherwise the ablation's direct evaluator.
    pub fn new(d: &DescriptorConfig, model: &ModelConfig, cvae: bool) -> Result<Self> {
        let model: Box<dyn DifficultyModel> = if cvae {
            Box::new(CvaeEvaluator::new(d.cells(), model.clone(), Device::Cpu)?)
        } else {
            Box::new(NoCvaeEvaluator::new(
                d.rows,
                d.cols,
                model.clone(),
                Device::Cpu,
            )?)
        };
        Ok(Self {
            model,
            descriptors: d.clone(),
            shift: 0.0,
        })
    }

    /// The evaluator a checkpoint's `tasks/` folder holds (its state and
    /// weights), or `None` when the run had not fitted one yet.
    pub fn from_checkpoint(
        d: &DescriptorConfig,
        model: &ModelConfig,
        cvae: bool,
        dir: &Path,
    ) -> Result<Option<Self>> {
        let state = TaclState::read(dir)?;
        if !state.fitted {
            return Ok(None);
        }
        let mut e = Self::new(d, model, cvae)?;
        e.load(dir)?;
        e.shift = state.prior_logit_shift;
        Ok(Some(e))
    }

    /// The model's name (`cvae` or `nocvae`), which names its weights file.
    pub fn model_name(&self) -> &'static str {
        self.model.name()
    }

    /// The weights file in a checkpoint's `tasks/` folder.
    pub fn weights_path(&self, dir: &Path) -> PathBuf {
        dir.join(format!("{}.safetensors", self.model_name()))
    }

    /// Writes the weights into `dir`.
    pub fn save(&self, dir: &Path) -> Result<()> {
        self.model.save(&self.weights_path(dir))
    }

    /// Reads the weights from `dir`.
    pub fn load(&mut self, dir: &Path) -> Result<()> {
        self.model.load(&self.weights_path(dir))
    }

    /// Writes the weights to `path`.
    pub fn save_file(&self, path: &Path) -> Result<()> {
        self.model.save(path)
    }

    /// Reads the weights from `path`.
    pub fn load_file(&mut self, path: &Path) -> Result<()> {
        self.model.load(path)
    }

    /// Descriptors of `segments` on `map`.
    pub fn describe(&self, map: &HeightMap, segments: &[SegmentRef]) -> DescriptorBatch {
        let mut b = DescriptorBatch::new(self.descriptors.cells());
        describe(map, &self.descriptors, segments, &mut b);
        b
    }

    /// The model's own failure probabilities (trained on balanced classes).
    pub fn predict_balanced(&self, batch: &DescriptorBatch) -> Vec<f32> {
        self.model.predict(batch)
    }

    /// Failure probability of each of `segments` on `map`, prior-corrected
    /// as the sampler reads it.
    pub fn predict(&self, map: &HeightMap, segments: &[SegmentRef]) -> Vec<f32> {
        self.score(&self.describe(map, segments))
    }

    /// Refits the model on `batch` with labels (1 = failed).
    pub fn fit(
        &mut self,
        batch: &DescriptorBatch,
        failed: &[f32],
        rng: &mut ChaCha8Rng,
    ) -> FitStats {
        self.model.fit(batch, failed, rng)
    }

    /// The logit shift of the prior correction.
    pub fn shift(&self) -> f32 {
        self.shift
    }

    /// Sets the logit shift of the prior correction.
    pub fn set_shift(&mut self, shift: f32) {
        self.shift = shift;
    }
}

impl SegmentScorer for Evaluator {
    fn score(&self, batch: &DescriptorBatch) -> Vec<f32> {
        let mut p = self.model.predict(batch);
        shift_probabilities(&mut p, self.shift);
        p
    }
}
