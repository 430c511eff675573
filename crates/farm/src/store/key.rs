//! The key of a stored evaluation ([`EvaluationKey`]): which chromosome of
//! a job, at which of the job's fidelities, as typed fields. Keys outlive a
//! run (a resumed job re-evaluates nothing it had), so the text form that
//! the SQLite store keeps is fixed: the genes' exact bits in hex, then
//! `@` and the digest of the settings at any fidelity but the job's own,
//! then `~` and the digest of the shifted settings on a moved grid
//! (`ga.shift_grid`). So no two fidelities, and no two lattices, share a
//! key.

use ftw_designer::{Chromosome, EvalKey};
use ftw_workspace::EstimatorSettings;

/// A stored evaluation's key.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(crate) struct EvaluationKey {
    /// The chromosome's genes, bit for bit.
    genes: Vec<u64>,
    /// The digest of the (centred) settings, `None` at the job's own.
    settings: Option<u64>,
    /// The digest of the settings on a moved grid, `None` on the cell
    /// centres.
    shift: Option<u64>,
}

/// The digest of estimator settings alone ([`EvalKey::digest`] of no genes).
fn digest(settings: &EstimatorSettings) -> u64 {
    EvalKey::new(&Chromosome::new(vec![]), settings).digest()
}

impl EvaluationKey {
    /// The key of `genes` evaluated at `settings` in a job whose own
    /// estimator settings are `job`.
    pub(crate) fn new(
        genes: &[f64],
        job: &EstimatorSettings,
        settings: &EstimatorSettings,
    ) -> EvaluationKey {
        let centred = EstimatorSettings {
            grid_shift: [0.0, 0.0],
            ..*settings
        };
        EvaluationKey {
            genes: genes.iter().map(|g| g.to_bits()).collect(),
            settings: (centred != *job).then(|| digest(&centred)),
            shift: (centred != *settings).then(|| digest(settings)),
        }
    }

    /// The key's text form (see the module doc).
    pub(crate) fn to_text(&self) -> String {
        let mut text: String = self.genes.iter().map(|g| format!("{g:016x}")).collect();
        if let Some(d) = self.settings {
            text += &format!("@{d:016x}");
        }
        if let Some(d) = self.shift {
            text += &format!("~{d:016x}");
        }
        text
    }

    /// The key of its text form (`None` for text that is not one).
    pub(crate) fn from_text(text: &str) -> Option<EvaluationKey> {
        let hex = |s: &str| {
            (s.len() == 16 && s.bytes().all(|b| b.is_ascii_hexdigit()))
                .then(|| u64::from_str_radix(s, 16).ok())
                .flatten()
        };
        let (rest, shift) = match text.split_once('~') {
            Some((rest, d)) => (rest, Some(hex(d)?)),
            None => (text, None),
        };
        let (genes, settings) = match rest.split_once('@') {
            Some((genes, d)) => (genes, Some(hex(d)?)),
            None => (rest, None),
        };
        if genes.is_empty() || genes.len() % 16 != 0 || !genes.is_ascii() {
            return None;
        }
        let genes = (0..genes.len() / 16)
            .map(|i| hex(&genes[16 * i..16 * i + 16]))
            .collect::<Option<Vec<u64>>>()?;
        Some(EvaluationKey {
            genes,
            settings,
            shift,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_kinematics::TaskKind;

    #[test]
    fn keys_tell_apart_neighbouring_floats_fidelities_and_lattices() {
        let job = EstimatorSettings::for_task(TaskKind::PlanarPosition);
        let a = 1.0f64;
        let b = f64::from_bits(a.to_bits() + 1);
        let key = |genes: &[f64], s: &EstimatorSettings| EvaluationKey::new(genes, &job, s);
        assert_ne!(key(&[a], &job), key(&[b], &job));
        assert_eq!(key(&[a, b], &job).to_text().len(), 32);
        let fine = EstimatorSettings {
            grid: job.grid / 4.0,
            ..job
        };
        let shifted = EstimatorSettings {
            grid_shift: [-0.5, 0.0],
            ..fine
        };
        let keys = [key(&[a], &job), key(&[a], &fine), key(&[a], &shifted)];
        assert_ne!(keys[0], keys[1]);
        assert_ne!(keys[1], keys[2]);
        assert!(!keys[0].to_text().contains(['@', '~']));
        assert!(keys[1].to_text().contains('@') && !keys[1].to_text().contains('~'));
        assert!(keys[2].to_text().contains('@') && keys[2].to_text().contains('~'));
        for k in keys {
            assert_eq!(EvaluationKey::from_text(&k.to_text()), Some(k));
        }
        for bad in [
            "",
            "abc",
            "3ff0000000000000@12",
            "3ff000000000000x",
            "3ff0000000000000~",
        ] {
            assert_eq!(EvaluationKey::from_text(bad), None, "{bad:?}");
        }
    }
}
