//! PBN held to the lab's E through the affine modulus of each candidate's bond network.

use crate::engine::particles::Particles;
use crate::error::Result;
use crate::io::config::Config;
use crate::math::GPA;
use crate::model::Model;
use crate::protocols::ucs;
use serde::Serialize;
use std::sync::Arc;

/// PBN held to the lab's E: the template's compression test on `seed` gives E, and the
/// affine (Voigt) modulus of its bond network on that seed's cylinder (`ucs::affine_modulus`)
/// gives E's shape, so that each candidate's PBN is scaled until its own affine modulus, times
/// the template's E over its affine modulus, is the lab's E. The affine modulus is
/// proportional to PBN and follows SFA, the bond length reading and MAXGAP's coordination.
#[derive(Clone, Debug, Serialize)]
pub struct ModulusTie {
    /// The lab's E [GPa].
    pub lab_gpa: f64,
    /// The template's E from its compression test [GPa].
    pub template_gpa: f64,
    /// The template's affine modulus [GPa].
    pub template_affine_gpa: f64,
    /// The seed of the compression test and of the cylinder.
    pub seed: u64,
    /// The unbonded cylinder of that seed.
    #[serde(skip)]
    cylinder: Arc<Particles>,
}

impl ModulusTie {
    /// The tie from the template's measured E on `seed`.
    pub fn new(
        template: &Config,
        seed: u64,
        template_gpa: f64,
        lab_gpa: f64,
    ) -> Result<ModulusTie> {
        let mut c = template.clone();
        c.seed = seed;
        let model = Model::from_config(&c)?;
        let cylinder = Arc::new(ucs::cylinder(&model)?);
        Ok(ModulusTie {
            lab_gpa,
            template_gpa,
            template_affine_gpa: ucs::affine_modulus(&model, &cylinder) / GPA,
            seed,
            cylinder,
        })
    }

    /// The E that `c` is expected to have [GPa], from its affine modulus.
    pub fn expected_gpa(&self, c: &Config) -> Option<f64> {
        let model = Model::from_config(c).ok()?;
        let affine = ucs::affine_modulus(&model, &self.cylinder) / GPA;
        Some(affine * self.template_gpa / self.template_affine_gpa)
    }

    /// Sets PBN of `c` so that its expected E is the lab's (left as it is when `c` is no
    /// valid model or makes no bond; its run reports that).
    pub fn apply(&self, c: &mut Config) {
        if let Some(e) = self.expected_gpa(c).filter(|e| *e > 0.0 && e.is_finite()) {
            c.bond.pbn *= self.lab_gpa / e;
        }
    }
}
