//! What a simulation TOML file may say, in the study's units (mm, GPa, MPa, g/cm3, m/s).
//!
//! Parameter names are LS-DYNA's field names in lowercase (`*DEFINE_DE_BOND`,
//! `*CONTROL_DISCRETE_ELEMENT`). Ranges are checked, and the model built, in `model` ([`crate::model::Model::from_config`]).

use crate::error::{Error, Result};
pub use crate::readings::{BondDamping, BondLength, BondRadius, GapRule, Moving, PlatenStiffness};

use serde::{Deserialize, Serialize};
use std::path::Path;

mod model;

/// A complete simulation: specimen, rock, bonds, contacts, platens, loading and numerics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// File format version; must be 1.
    #[serde(default = "one")]
    pub version: u32,
    /// Seed of the packing (default: 1). `--seed` overrides it.
    #[serde(default = "one_u64")]
    pub seed: u64,
    /// The disc and its particles.
    #[serde(default)]
    pub specimen: SpecimenConfig,
    /// Rock properties of the DES material (`*MAT`).
    #[serde(default)]
    pub material: MaterialConfig,
    /// Parallel bonds (`*DEFINE_DE_BOND`).
    pub bond: BondConfig,
    /// Contacts between unbonded particles (`*CONTROL_DISCRETE_ELEMENT`).
    #[serde(default)]
    pub contact: ContactConfig,
    /// The two steel platens (`*DEFINE_DE_TO_SURFACE_COUPLING`).
    #[serde(default)]
    pub platen: PlatenConfig,
    /// Test protocol.
    #[serde(default)]
    pub loading: LoadingConfig,
    /// Time stepping.
    #[serde(default)]
    pub numerics: NumericsConfig,
    /// The lab's test system (seating, machine compliance) added to the platen travel.
    #[serde(default)]
    pub test_system: TestSystemConfig,
}

/// The disc specimen and its packing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpecimenConfig {
    /// Disc diameter [mm] (default: 50).
    #[serde(default = "d_diameter")]
    pub diameter_mm: f64,
    /// Disc thickness [mm] (default: 25).
    #[serde(default = "d_thickness")]
    pub thickness_mm: f64,
    /// Smallest particle radius [mm] (default: 1.75).
    #[serde(default = "d_rmin")]
    pub r_min_mm: f64,
    /// Largest particle radius [mm] (default: 2.0).
    #[serde(default = "d_rmax")]
    pub r_max_mm: f64,
    /// Target solid fraction of the disc, 0.3-0.64 (default: 0.6).
    #[serde(default = "d_packing")]
    pub packing_density: f64,
    /// Optional weak layers (foliation): parallel planes whose bonds are weaker.
    #[serde(default)]
    pub layers: Option<LayersConfig>,
    /// Height over diameter of the compression cylinder (`--test ucs`), whose diameter is
    /// `diameter_mm` (default: 2, ISRM).
    #[serde(default = "d_height_ratio")]
    pub ucs_height_ratio: f64,
}

/// Parallel weak planes through the disc, for foliated rock.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayersConfig {
    /// Angle of the layer planes to the loading axis [deg] (0 = parallel to the load).
    pub angle_deg: f64,
    /// Distance between layer planes [mm].
    pub spacing_mm: f64,
    /// Factor on PBN_S and PBS_S of the bonds that cross a plane, in (0, 1]. One plane passes through the centre.
    pub strength_factor: f64,
}

/// Rock properties.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialConfig {
    /// Particle density [g/cm3] (default: 2.75).
    #[serde(default = "d_rho")]
    pub density_g_cm3: f64,
    /// Young's modulus of the DES material, the base of NORMK [GPa] (default: 20.76).
    #[serde(default = "d_e")]
    pub youngs_modulus_gpa: f64,
    /// Poisson's ratio of the DES material (default: 0.25).
    #[serde(default = "d_nu")]
    pub poisson_ratio: f64,
}

/// `*DEFINE_DE_BOND` (BDFORM = 1, IDIST = 0).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BondConfig {
    /// PBN, parallel-bond modulus [GPa].
    pub pbn: f64,
    /// PBS, bond shear/normal stiffness ratio (default: 0.25).
    #[serde(default = "d_pbs")]
    pub pbs: f64,
    /// PBN_S, bond tensile strength [MPa]; 0 = unbreakable in tension.
    pub pbn_s: f64,
    /// PBS_S, bond shear strength [MPa]; 0 = unbreakable in shear.
    pub pbs_s: f64,
    /// SFA, bond radius multiplier: R̄ = SFA min(r_A, r_B) (default: 1).
    #[serde(default = "d_one")]
    pub sfa: f64,
    /// ALPHA, numerical damping, 0-1 (default: 0).
    #[serde(default)]
    pub alpha: f64,
    /// BENDSF, weight of bending/twisting in failure; -1 leaves them out, 0 means 1 (default: 1).
    #[serde(default = "d_one")]
    pub bendsf: f64,
    /// MAXGAP: > 0 ratio of min radius, < 0 absolute gap [mm] (default: 1e-4).
    #[serde(default = "d_maxgap")]
    pub maxgap: f64,
    /// Reading of MAXGAP: `lsdyna`, `ratio` or `touching` (default: lsdyna).
    #[serde(default = "d_gap_rule")]
    pub maxgap_rule: GapRule,
    /// At most this many bonds per particle, to its nearest partners (a MAXNEI-like cap; a
    /// pair bonds when each is among the other's nearest); 0 = no cap (default: 0).
    #[serde(default)]
    pub max_bonds: u32,
    /// Base of R̄: `min`, `harmonic` or `mean` of the two radii (default: min).
    #[serde(default = "d_bond_radius")]
    pub radius_rule: BondRadius,
    /// Base length of k̄n: `radii` or `initial-length` (default: radii).
    #[serde(default = "d_bond_length")]
    pub stiffness_length: BondLength,
    /// Reading of ALPHA: `local` or `dashpot` (default: local).
    #[serde(default = "d_bond_damping")]
    pub damping: BondDamping,
    /// IDIST, scatter of the bond strengths: 0 = one value, 1 = Gaussian (PBN_S, PBS_S the
    /// means, `strength_cov` the spread), 2 = Weibull (PBN_S, PBS_S the scales,
    /// `weibull_modulus` the shape); one factor per bond on both strengths, drawn from the
    /// seed (default: 0).
    #[serde(default)]
    pub idist: i32,
    /// Coefficient of variation of the bond strengths with IDIST 1 (default: 0).
    #[serde(default)]
    pub strength_cov: f64,
    /// Weibull shape of the bond strengths with IDIST 2 (default: 0).
    #[serde(default)]
    pub weibull_modulus: f64,
    /// Size scaling of the strengths, (size_reference_mm / D)^n (Weibull weakest link;
    /// default: 0, none).
    #[serde(default)]
    pub size_exponent: f64,
    /// Diameter at which the size scaling is 1 [mm] (default: 50).
    #[serde(default = "d_size_ref")]
    pub size_reference_mm: f64,
    /// Rate dependence of the strengths, 1 + C ln(loading.lab_rate_kn_s /
    /// rate_reference_kn_s) (default: 0, none).
    #[serde(default)]
    pub rate_coefficient: f64,
    /// Lab loading rate at which the rate factor is 1 [kN/s] (default: 0.0067).
    #[serde(default = "d_rate_ref")]
    pub rate_reference_kn_s: f64,
}

/// `*CONTROL_DISCRETE_ELEMENT`: contacts between unbonded (or broken) pairs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactConfig {
    /// NDAMP, normal damping as a fraction of critical (default: 0).
    #[serde(default)]
    pub ndamp: f64,
    /// TDAMP, tangential damping as a fraction of critical (default: 0).
    #[serde(default)]
    pub tdamp: f64,
    /// FRIC, Coulomb friction; 0 turns particle rotation off (default: 0).
    #[serde(default)]
    pub fric: f64,
    /// FRICR, rolling friction (default: 0).
    #[serde(default)]
    pub fricr: f64,
    /// NORMK, scale of the normal spring k_n = NORMK (K r_A series K r_B), K the bulk modulus (default: 0.01).
    #[serde(default = "d_normk")]
    pub normk: f64,
    /// SHEARK, ratio k_t / k_n (default: 0.2857).
    #[serde(default = "d_sheark")]
    pub sheark: f64,
    /// PARALLEL: 0 = no contact force between bonded particles, 1 = contact force as well (default: 0).
    #[serde(default)]
    pub parallel: u8,
    /// IGNORE: 0 = initial overlaps push at once, as LS-DYNA's default; 1 = each pair's
    /// initial overlap is subtracted from its contact overlap, shrinking as the pair separates
    /// (default: 0).
    #[serde(default)]
    pub ignore: u8,
}

/// The two rigid, flat steel platens.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatenConfig {
    /// Platen Young's modulus [GPa] (default: 200).
    #[serde(default = "d_steel_e")]
    pub youngs_modulus_gpa: f64,
    /// Platen Poisson's ratio (default: 0.3).
    #[serde(default = "d_steel_nu")]
    pub poisson_ratio: f64,
    /// Platen density [g/cm3] (default: 7); the platens are kinematic, so it is recorded only.
    #[serde(default = "d_steel_rho")]
    pub density_g_cm3: f64,
    /// Platen-rock Coulomb friction (default: 0.39).
    #[serde(default = "d_platen_fric")]
    pub fric: f64,
    /// Platen-rock rolling friction (default: 0).
    #[serde(default)]
    pub fricr: f64,
    /// Platen-rock normal damping, fraction of critical (default: 0.5).
    #[serde(default = "d_platen_damp")]
    pub damp: f64,
    /// SFP, scale factor on the platen contact stiffness (default: 1).
    #[serde(default = "d_one")]
    pub sfp: f64,
    /// Stiffness rule: `steel`, `des`, `geometric` or `soft` (default: steel).
    #[serde(default = "d_platen_stiffness")]
    pub stiffness: PlatenStiffness,
    /// SOFSCL, scale factor of the `soft` stiffness, 0-1 (default: 0.1, LS-DYNA's).
    #[serde(default = "d_sofscl")]
    pub sofscl: f64,
}

/// Test protocol.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadingConfig {
    /// Speed at which the platens close [m/s] (default: 0.25, shown quasi-static in the
    /// README).
    #[serde(default = "d_velocity")]
    pub velocity_m_s: f64,
    /// A numerical device, off by default: the closing speed on the elastic branch [m/s],
    /// until the most loaded bond reaches `slow_at` of its strength or a bond breaks, then
    /// `velocity_m_s` for the rest of the run (README, "Quasi-static loading").
    #[serde(default)]
    pub elastic_velocity_m_s: Option<f64>,
    /// The failure ratio max(σ/PBN_S, τ/PBS_S) of the most loaded bond at which the platen
    /// slows to `velocity_m_s`, 0-1 (default: 0.5).
    #[serde(default = "d_slow_at")]
    pub slow_at: f64,
    /// Which platens move: `top` (the study's) or `both` (default: top).
    #[serde(default = "d_moving")]
    pub moving: Moving,
    /// Platen travel over which the speed ramps up linearly from zero [mm] (default: 0.01).
    #[serde(default = "d_ramp")]
    pub ramp_mm: f64,
    /// Without `until_split`: stop once the force has dropped below this fraction of the
    /// peak, as a lab machine ends the test, 0-1 (default: 0.1, where the broken disc's
    /// mode no longer changes: docs/model.md, "The end of the test").
    #[serde(default = "d_stop")]
    pub stop_fraction: f64,
    /// Stop at this platen travel whatever happens [mm] (default: 4).
    #[serde(default = "d_max_disp")]
    pub max_displacement_mm: f64,
    /// Load until a crack has cut through the disc and then `post_split_mm` further, whatever
    /// the force does, instead of the lab's end at `stop_fraction` (default: false).
    #[serde(default)]
    pub until_split: bool,
    /// Platen travel between two curve samples [mm] (default: 0.002).
    #[serde(default = "d_sample")]
    pub sample_mm: f64,
    /// Platen travel past the through-crack before the run stops, so that secondary cracks
    /// can form [mm] (default: 0.3).
    #[serde(default = "d_post_split")]
    pub post_split_mm: f64,
    /// The lab loading rate this run stands for [kN/s], read only by
    /// `bond.rate_coefficient` (default: `bond.rate_reference_kn_s`).
    #[serde(default)]
    pub lab_rate_kn_s: Option<f64>,
}

/// The lab's test system between the rock and the displacement reading: what a
/// displacement measured at the crosshead adds to the platen travel (default: nothing).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestSystemConfig {
    /// Seating (microcrack and contact closure, the "toe"): u_c (1 - exp(-F / F_c)) [mm].
    #[serde(default)]
    pub closure_mm: f64,
    /// The force F_c over which the seating closes [kN].
    #[serde(default)]
    pub closure_kn: f64,
    /// Machine and platen compliance 1 / k_m, a series spring [mm/kN].
    #[serde(default)]
    pub compliance_mm_per_kn: f64,
    /// Seating as a plateau: travel at a pre-load the machine holds, read before the ramp
    /// [mm].
    #[serde(default)]
    pub plateau_mm: f64,
    /// The pre-load the plateau is held at [kN].
    #[serde(default)]
    pub plateau_kn: f64,
}

/// Explicit time stepping.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NumericsConfig {
    /// Time step as a fraction of the Verlet stability limit 2 / ω_max, 0-1 (default: 0.8).
    #[serde(default = "d_dt_safety")]
    pub dt_safety: f64,
    /// Verlet-list skin as a fraction of r_min (default: 0.2).
    #[serde(default = "d_skin")]
    pub skin: f64,
    /// Rotational inertia scaling, a numerical device, off by default: every sphere's moment of
    /// inertia is this times 2/5 m r², 1-100 (default: 1; 3 lets the translational limit bind
    /// the step, README "Quasi-static loading").
    #[serde(default = "d_one")]
    pub inertia_scale: f64,
}

fn one() -> u32 {
    1
}
fn one_u64() -> u64 {
    1
}
fn d_one() -> f64 {
    1.0
}
fn d_diameter() -> f64 {
    50.0
}
fn d_thickness() -> f64 {
    25.0
}
fn d_height_ratio() -> f64 {
    2.0
}
fn d_size_ref() -> f64 {
    50.0
}
fn d_rate_ref() -> f64 {
    0.0067
}
fn d_rmin() -> f64 {
    1.75
}
fn d_rmax() -> f64 {
    2.0
}
fn d_packing() -> f64 {
    0.6
}
fn d_rho() -> f64 {
    2.75
}
fn d_e() -> f64 {
    20.76
}
fn d_nu() -> f64 {
    0.25
}
fn d_pbs() -> f64 {
    0.25
}
fn d_maxgap() -> f64 {
    1e-4
}
fn d_gap_rule() -> GapRule {
    GapRule::Lsdyna
}
fn d_bond_radius() -> BondRadius {
    BondRadius::Min
}
fn d_bond_length() -> BondLength {
    BondLength::Radii
}
fn d_bond_damping() -> BondDamping {
    BondDamping::Local
}
fn d_normk() -> f64 {
    0.01
}
fn d_sheark() -> f64 {
    0.2857
}
fn d_steel_e() -> f64 {
    200.0
}
fn d_steel_nu() -> f64 {
    0.3
}
fn d_steel_rho() -> f64 {
    7.0
}
fn d_platen_fric() -> f64 {
    0.39
}
fn d_platen_damp() -> f64 {
    0.5
}
fn d_sofscl() -> f64 {
    0.1
}
fn d_platen_stiffness() -> PlatenStiffness {
    PlatenStiffness::Steel
}
fn d_moving() -> Moving {
    Moving::Top
}
fn d_velocity() -> f64 {
    0.25
}
fn d_slow_at() -> f64 {
    0.5
}
fn d_ramp() -> f64 {
    0.01
}
fn d_stop() -> f64 {
    0.1
}
fn d_max_disp() -> f64 {
    4.0
}
fn d_post_split() -> f64 {
    0.3
}
fn d_sample() -> f64 {
    0.002
}
fn d_dt_safety() -> f64 {
    0.8
}
fn d_skin() -> f64 {
    0.2
}

impl Default for SpecimenConfig {
    fn default() -> Self {
        SpecimenConfig {
            diameter_mm: d_diameter(),
            thickness_mm: d_thickness(),
            r_min_mm: d_rmin(),
            r_max_mm: d_rmax(),
            packing_density: d_packing(),
            layers: None,
            ucs_height_ratio: d_height_ratio(),
        }
    }
}

impl Default for MaterialConfig {
    fn default() -> Self {
        MaterialConfig {
            density_g_cm3: d_rho(),
            youngs_modulus_gpa: d_e(),
            poisson_ratio: d_nu(),
        }
    }
}

impl Default for ContactConfig {
    fn default() -> Self {
        ContactConfig {
            ndamp: 0.0,
            tdamp: 0.0,
            fric: 0.0,
            fricr: 0.0,
            normk: d_normk(),
            sheark: d_sheark(),
            parallel: 0,
            ignore: 0,
        }
    }
}

impl Default for PlatenConfig {
    fn default() -> Self {
        PlatenConfig {
            youngs_modulus_gpa: d_steel_e(),
            poisson_ratio: d_steel_nu(),
            density_g_cm3: d_steel_rho(),
            fric: d_platen_fric(),
            fricr: 0.0,
            damp: d_platen_damp(),
            sfp: 1.0,
            stiffness: d_platen_stiffness(),
            sofscl: d_sofscl(),
        }
    }
}

impl Default for LoadingConfig {
    fn default() -> Self {
        LoadingConfig {
            velocity_m_s: d_velocity(),
            elastic_velocity_m_s: None,
            slow_at: d_slow_at(),
            moving: d_moving(),
            ramp_mm: d_ramp(),
            stop_fraction: d_stop(),
            max_displacement_mm: d_max_disp(),
            until_split: false,
            sample_mm: d_sample(),
            post_split_mm: d_post_split(),
            lab_rate_kn_s: None,
        }
    }
}

impl Default for NumericsConfig {
    fn default() -> Self {
        NumericsConfig {
            dt_safety: d_dt_safety(),
            inertia_scale: 1.0,
            skin: d_skin(),
        }
    }
}

impl Config {
    /// Parses TOML text; `path` only labels errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<Config> {
        toml::from_str(text).map_err(|e| Error::Toml {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    /// Reads and parses a TOML file.
    pub fn load(path: &Path) -> Result<Config> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Config::from_toml(&text, path)
    }

    /// The config as TOML text, complete (every default written out).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a Config always serialises")
    }
}
