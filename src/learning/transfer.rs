//! Transfer from a source task (Sec. 5.3-5.4, App. F.3): the source's
//! learned dynamics model (and, GTTP → GTTP, its forward-kinematics model),
//! frozen or fine-tuned on the target task; and the source's task-agnostic
//! proposal, mixed with the target's learned policy, its weight annealed
//! linearly from 1 to 0 over M learner steps.
//!
//! The source of both is `make pretrain`'s output for the source column
//! (`assets/pretrained/<body>_<task>/`): the model trained on the data of the
//! source task's agent, and the proposal trained by BC alongside it.

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::model_learner::{fresh_kinematics, ModelConfig, ModelLearner};
use crate::job::{ModelTransfer, TransferSpec};
use crate::bodies::Body;
use crate::models::learned::weights::{load_model_manifest, read_nets};
use crate::models::learned::ExactKinematics;
use crate::nets::GaussianNet;
use crate::proposals::network::{load_manifest, NetworkProposal, PROPOSAL_FILE};
use crate::Error;

impl TransferSpec {
    /// The source's task-agnostic proposal (proprioception in), for a target
    /// whose proprioception has `proprio_len` numbers and actions `action_len`.
    pub fn proposal(&self, proprio_len: usize, action_len: usize) -> Result<GaussianNet, Error> {
        let dir = self.dir();
        let m = load_manifest(&dir)?;
        if m.proprio_len != proprio_len || m.action_len != action_len {
            return Err(Error::Job(format!(
                "{}: the proposal reads {} proprioceptive numbers and writes {} actions, the target has {proprio_len} and {action_len} (fix: transfer within one body)",
                dir.display(),
                m.proprio_len,
                m.action_len
            )));
        }
        // Its own input width: it reads the proprioceptive prefix only.
        crate::pretrained::check_weights(&dir.join(PROPOSAL_FILE), &m.sha256)?;
        Ok(NetworkProposal::load(&dir.join(PROPOSAL_FILE), "proposal", m.proprio_len, &m.proposal_hidden, m.action_len, m.proprio_len)?.into_net())
    }

    /// The model learner of a run that transfers its model: the source's
    /// dynamics network (its scales included), the source's FK network when
    /// `kinematics`, else (a GTTP target) a fresh one from `seed`; frozen
    /// parts are not updated. `config.hidden` must be the source's widths.
    pub fn model_learner(&self, body: &Arc<dyn Body>, with_kinematics: bool, config: &ModelConfig, seed: u64) -> Result<ModelLearner, Error> {
        if self.model.is_none() {
            return Err(Error::Job("this run does not transfer a model".into()));
        }
        if config.ensemble > 1 || config.stochastic {
            return Err(Error::Job("a transferred model is one deterministic network (fix: leave learned_model.ensemble and .stochastic unset)".into()));
        }
        let dir = self.dir();
        let m = load_model_manifest(&dir)?;
        let fix = |what: &str, ours: &[usize], theirs: &[usize]| {
            Error::Job(format!(
                "{}: the source's {what} has hidden widths {theirs:?}, this budget's learned_model has {ours:?} (fix: set the budget's learned_model.{what} to {theirs:?})",
                dir.display()
            ))
        };
        if m.hidden != config.hidden {
            return Err(fix("hidden", &config.hidden, &m.hidden));
        }
        if m.proprio_len != body.proprio_layout().len() || m.action_len != body.action_len() {
            return Err(Error::Job(format!("{}: the model is not of this body (fix: transfer within one body)", dir.display())));
        }
        let (dynamics, source_kinematics) = read_nets(&dir, &m, body.as_ref())?;
        let kinematics = if !with_kinematics {
            None
        } else if self.kinematics {
            let net = source_kinematics.ok_or_else(|| Error::Job(format!("{}: the source has no forward-kinematics model (fix: transfer it from a GTTP source only)", dir.display())))?;
            let hidden = m.kinematics_hidden.clone().unwrap_or_default();
            if hidden != config.kinematics_hidden {
                return Err(fix("kinematics_hidden", &config.kinematics_hidden, &hidden));
            }
            Some((net, ExactKinematics::new(body.clone())))
        } else {
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6d6f_6465_6c00);
            Some(fresh_kinematics(body, config, &mut rng).map_err(|e| Error::Job(format!("{}: {e}", dir.display())))?)
        };
        let mut learner = ModelLearner::new(dynamics, kinematics, config).map_err(|e| Error::Job(format!("{}: {e}", dir.display())))?;
        self.freeze(&mut learner);
        Ok(learner)
    }

    /// Marks what a frozen transfer keeps fixed: the dynamics, and the FK
    /// model when it was transferred too (a fresh FK model still learns).
    pub fn freeze(&self, learner: &mut ModelLearner) {
        if self.model == Some(ModelTransfer::Frozen) {
            learner.freeze(true, self.kinematics);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(anneal_steps: Option<u64>) -> TransferSpec {
        TransferSpec { source: "ant_gttp".into(), identity: String::new(), model: None, kinematics: false, anneal_steps }
    }

    #[test]
    fn the_reloaded_weight_falls_linearly_from_one_to_zero_over_m_steps() {
        let s = spec(Some(100));
        assert_eq!(s.mixture_weight(0), 1.0);
        assert!((s.mixture_weight(25) - 0.75).abs() < 1e-12);
        assert_eq!(s.mixture_weight(100), 0.0);
        assert_eq!(s.mixture_weight(1000), 0.0);
        assert_eq!(spec(None).mixture_weight(0), 0.0, "no proposal transfer: the policy alone");
    }

    #[test]
    fn names_are_the_catalogues() {
        for (t, n) in [(ModelTransfer::FineTuned, "fine_tuned"), (ModelTransfer::Frozen, "frozen")] {
            assert_eq!(serde_json::to_string(&t).unwrap(), format!("\"{n}\""));
            assert_eq!(serde_json::from_str::<ModelTransfer>(&format!("\"{n}\"")).unwrap(), t);
        }
        assert!(serde_json::from_str::<ModelTransfer>("\"thawed\"").is_err());
    }
}
