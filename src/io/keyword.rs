//! LS-DYNA keyword decks: the whole Brazilian test written as a deck a user can run, and the
//! fields bpmcal uses read back from any deck.
//!
//! Units are the consistent system mm, ms, kg, kN (stress GPa, density kg/mm³, speed mm/ms =
//! m/s), the one the study's MAXGAP = -1.3 (mm) implies. A bpmcal config keeps PBN in GPa and
//! the strengths in MPa, so PBN_S and PBS_S are divided by 1000 on the way out.
//!
//! The cards follow the keyword schema of Ansys' `ansys-dyna-core` 0.12.1, which is generated
//! from LS-DYNA's keyword database; `tests/lsdyna/check_deck.py` loads every deck bpmcal writes
//! with it. Fields of newer manual generations (IDIST, MAXCN, BINARY and BENDSF on
//! `*DEFINE_DE_BOND`) are written only where a config sets them away from their defaults.

use crate::error::{Error, Result};
use crate::io::config::{
    BondDamping, BondLength, BondRadius, Config, GapRule, Moving, PlatenStiffness,
};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// One DES sphere in deck units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre [mm].
    pub pos: [f64; 3],
    /// Radius [mm].
    pub radius: f64,
    /// Mass [kg].
    pub mass: f64,
    /// Moment of inertia [kg mm²].
    pub inertia: f64,
}

/// The packed specimen between its platens, in deck units.
#[derive(Clone, Debug)]
pub struct Specimen {
    /// The spheres; DES node and element `i + 1`.
    pub spheres: Vec<Sphere>,
    /// Height of the bottom and top platen faces [mm] (loading along y).
    pub faces: (f64, f64),
}

/// Part, section and material ids of the deck.
const DES: i64 = 1;
const TOP: i64 = 2;
const BOTTOM: i64 = 3;
const PLATENS: i64 = 1;
const SPEED: i64 = 1;
/// Shell thickness of the platens [mm]: their mid-surface sits half of it behind the face.
const SHELL_T: f64 = 1.0;
/// Platen shell elements per side, at most.
const SHELL_N: usize = 12;
/// LS-DYNA's NBUF default, written as such.
const NBUF: i64 = 6;

/// A real in a 10-character field, with as many significant digits as fit in 9 (a blank
/// keeps neighbours apart).
fn field(v: f64) -> String {
    format!("{:>10}", short(v, 9))
}

/// `v` in at most `width` characters: plain or in exponent form, whichever is nearer.
fn short(v: f64, width: usize) -> String {
    if v == 0.0 {
        return "0.0".into();
    }
    let trim = |s: String| -> String {
        let (m, e) = match s.split_once('e') {
            Some((m, e)) => (m.to_string(), format!("e{e}")),
            None => (s, String::new()),
        };
        if !m.contains('.') {
            return format!("{m}{e}");
        }
        let m = m.trim_end_matches('0');
        let m = if m.ends_with('.') {
            format!("{m}0")
        } else {
            m.to_string()
        };
        format!("{m}{e}")
    };
    let plain = (0..=12)
        .rev()
        .map(|p| format!("{v:.p$}"))
        .find(|s| s.len() <= width && s.contains('.'))
        .map(trim);
    let exp = (0..=12)
        .rev()
        .map(|p| format!("{v:.p$e}"))
        .find(|s| s.len() <= width)
        .map(trim);
    let err = |s: &String| (s.parse::<f64>().unwrap_or(f64::INFINITY) - v).abs();
    match (plain, exp) {
        (Some(p), Some(e)) if err(&e) < err(&p) => e,
        (Some(p), _) => p,
        (None, Some(e)) => e,
        (None, None) => format!("{v:e}"),
    }
}

fn int(v: i64) -> String {
    format!("{v:>10}")
}

fn blank() -> String {
    " ".repeat(10)
}

fn card(s: &mut String, names: &str, values: &[String]) {
    let _ = writeln!(s, "$#{}", &names[2.min(names.len())..]);
    s.push_str(&values.concat());
    s.push('\n');
}

/// A comment line.
fn note(s: &mut String, text: &str) {
    let _ = writeln!(s, "$ {text}");
}

fn heading(names: &[&str]) -> String {
    names.iter().map(|n| format!("{n:>10}")).collect()
}

/// `*DEFINE_DE_BOND`, `*CONTROL_DISCRETE_ELEMENT` and `*DEFINE_DE_TO_SURFACE_COUPLING` of `c`:
/// the cards a user pastes into a deck of their own (DES part 1, platen part set 1).
pub fn cards(c: &Config) -> String {
    let b = &c.bond;
    let k = &c.contact;
    let p = &c.platen;
    let mut s = String::new();
    s.push_str("*DEFINE_DE_BOND\n");
    if b.idist != 0 {
        card(
            &mut s,
            &heading(&["SID", "STYPE", "BDFORM", "IDIST", "MAXCN", "BINARY"]),
            &[
                int(DES),
                int(3),
                int(1),
                int(b.idist as i64),
                int(0),
                int(0),
            ],
        );
        let spread = match b.idist {
            1 => format!("a CoV of {} (Gaussian)", b.strength_cov),
            _ => format!("a Weibull shape of {}", b.weibull_modulus),
        };
        note(&mut s, &format!("bpmcal: IDIST {} with {spread} on PBN_S and PBS_S, one factor per bond; the card carrying the spread is in no schema bpmcal has (IDIST itself is a newer-manual field)", b.idist));
    } else {
        card(
            &mut s,
            &heading(&["SID", "STYPE", "BDFORM"]),
            &[int(DES), int(3), int(1)],
        );
    }
    if b.size_exponent != 0.0 || b.rate_coefficient != 0.0 {
        note(&mut s, "bpmcal: PBN_S and PBS_S are before the size and rate factors, which are no LS-DYNA fields");
    }
    let bendsf = if b.bendsf == 1.0 {
        blank()
    } else {
        field(b.bendsf)
    };
    if b.bendsf != 1.0 {
        note(&mut s, "bpmcal: BENDSF (column 7) is a newer-manual field; older generations leave the column unused");
    }
    card(
        &mut s,
        &heading(&[
            "PBN", "PBS", "PBN_S", "PBS_S", "SFA", "ALPHA", "BENDSF", "MAXGAP",
        ]),
        &[
            field(b.pbn),
            field(b.pbs),
            field(b.pbn_s / 1e3),
            field(b.pbs_s / 1e3),
            field(b.sfa),
            field(b.alpha),
            bendsf,
            field(b.maxgap),
        ],
    );
    s.push_str("*CONTROL_DISCRETE_ELEMENT\n");
    card(
        &mut s,
        &heading(&[
            "NDAMP", "TDAMP", "FRICS", "FRICR", "NORMK", "SHEARK", "CAP", "MXNSC",
        ]),
        &[
            field(k.ndamp),
            field(k.tdamp),
            field(k.fric),
            field(k.fricr),
            field(k.normk),
            field(k.sheark),
            int(0),
            int(0),
        ],
    );
    card(
        &mut s,
        &heading(&[
            "GAMMA", "VOL", "ANG", "GAP", "", "IGNORE", "NBUF", "PARALLEL",
        ]),
        &[
            field(0.0),
            field(0.0),
            field(0.0),
            field(0.0),
            blank(),
            int(k.ignore as i64),
            int(NBUF),
            int(k.parallel as i64),
        ],
    );
    s.push_str("*DEFINE_DE_TO_SURFACE_COUPLING\n");
    card(
        &mut s,
        &heading(&["SLAVE", "MASTER", "STYPE", "MTYPE"]),
        &[int(DES), int(PLATENS), int(3), int(0)],
    );
    card(
        &mut s,
        &heading(&[
            "FRICS", "FRICD", "DAMP", "BSORT", "LCVX", "LCVY", "LCVZ", "WEARC",
        ]),
        &[
            field(p.fric),
            field(p.fricr),
            field(p.damp),
            int(100),
            int(0),
            int(0),
            int(0),
            field(0.0),
        ],
    );
    card(
        &mut s,
        &heading(&["W1", "W2", "W3", "W4", "W5", "W6", "W7", "W8"]),
        &[],
    );
    card(
        &mut s,
        &heading(&["SFP", "SFT", "", "", "", "CID_RCF", "BT", "DT"]),
        &[
            field(p.sfp),
            field(1.0),
            blank(),
            blank(),
            blank(),
            int(0),
            field(0.0),
            field(1e20),
        ],
    );
    s
}

/// What each field was written under: bpmcal's readings of the fields LS-DYNA's manual leaves
/// open (the project's reference notes, `../shared/reference/model.md` §0), and what the deck cannot carry.
fn readings(c: &Config) -> Vec<String> {
    let b = &c.bond;
    let mut v = vec![
        match b.stiffness_length {
            BondLength::Radii => "PBN: bond normal stiffness per area PBN / (r_A + r_B) (Potyondy & Cundall 2004)",
            BondLength::InitialLength => "PBN: bond normal stiffness per area PBN / L0, the centre distance at bonding",
        }
        .to_string(),
        format!(
            "SFA: bond radius SFA x {} of the two radii",
            match b.radius_rule {
                BondRadius::Min => "the smaller",
                BondRadius::Harmonic => "the harmonic mean",
                BondRadius::Mean => "the mean",
            }
        ),
        match b.maxgap_rule {
            GapRule::Lsdyna => "MAXGAP: < 0 an absolute gap in mm, > 0 a ratio of the smaller radius (the manual's rule)",
            GapRule::Ratio => "MAXGAP: |MAXGAP| read as a ratio of the smaller radius (not the manual's rule: LS-DYNA reads a negative MAXGAP as mm)",
            GapRule::Touching => "MAXGAP: not used; only touching pairs bonded (LS-DYNA will bond by MAXGAP)",
        }
        .to_string(),
        match b.damping {
            BondDamping::Local => "ALPHA: Cundall local damping of the bonded spheres",
            BondDamping::Dashpot => "ALPHA: a dashpot on each bond at this fraction of critical",
        }
        .to_string(),
        "NORMK: k_n = NORMK (K r_A series K r_B), K the bulk modulus of the DES *MAT".into(),
        format!(
            "SFP: platen stiffness {}",
            match c.platen.stiffness {
                PlatenStiffness::Steel => "NORMK SFP (K_rock r series K_steel r) (LS-DYNA's ISOFT = 0 may take the DES material alone)",
                PlatenStiffness::Des => "NORMK SFP K_rock r, from the DES material (ISOFT = 0)",
                PlatenStiffness::Geometric => "NORMK SFP sqrt(K_rock K_steel) r (ISOFT = 1, a field the 0.12.1 schema does not have)",
                PlatenStiffness::Soft => "SFP 0.5 SOFSCL m / dt^2, the soft rule (ISOFT = 2, a field the 0.12.1 schema does not have)",
            }
        ),
        if c.contact.ignore == 0 {
            "IGNORE 0: initial overlaps push at once".into()
        } else {
            "IGNORE 1: bpmcal subtracts each pair's initial overlap until it separates; LS-DYNA skips the contact force of initially overlapping DES".into()
        },
    ];
    if c.numerics.inertia_scale != 1.0 {
        v.push(format!(
            "INERTIA: {} x 2/5 m r^2, as bpmcal ran (numerics.inertia_scale); divide by it for plain spheres",
            c.numerics.inertia_scale
        ));
    }
    if c.loading.elastic_velocity_m_s.is_some() {
        v.push("speed: bpmcal ran the elastic branch faster (loading.elastic_velocity_m_s); the deck runs at velocity_m_s throughout".into());
    }
    let t = &c.test_system;
    if t.closure_mm != 0.0 || t.compliance_mm_per_kn != 0.0 {
        v.push(format!(
            "test system: seating {} mm over {} kN and compliance {} mm/kN are added to the platen travel in post-processing; no card carries them",
            t.closure_mm, t.closure_kn, t.compliance_mm_per_kn
        ));
    }
    v.push("the run: bpmcal stops at the loading.stop_fraction drop after the peak; the deck runs to the travel cap".into());
    v
}

/// The whole Brazilian test of `c` on `specimen`, ready to run: units, the DES part with its
/// spheres, bonds, contacts and material, two rigid shell platens (the top one moving at the
/// config's speed, the bottom one fixed), their coupling, termination, time step and output.
pub fn deck(c: &Config, specimen: &Specimen) -> String {
    let l = &c.loading;
    let v = l.velocity_m_s; // mm/ms
    let t_ramp = if l.ramp_mm > 0.0 {
        2.0 * l.ramp_mm / v
    } else {
        0.0
    };
    let end = t_ramp + l.max_displacement_mm / v;
    let mut s = String::from("*KEYWORD\n*TITLE\n");
    let _ = writeln!(
        s,
        "bpmcal Brazilian disc D {} mm t {} mm, seed {}",
        c.specimen.diameter_mm, c.specimen.thickness_mm, c.seed
    );
    note(
        &mut s,
        &format!(
            "bpmcal {}: units mm, ms, kg, kN (stress GPa, density kg/mm^3, speed mm/ms = m/s)",
            env!("CARGO_PKG_VERSION")
        ),
    );
    note(&mut s, "parts: 1 the DES disc, 2 the top platen (moving), 3 the bottom platen (fixed); loading along y");
    note(
        &mut s,
        "bpmcal's readings of the fields the manual leaves open (what LS-DYNA does may differ):",
    );
    for r in readings(c) {
        note(&mut s, &format!("  {r}"));
    }
    note(&mut s, "compare after the run: the peak force (BNDOUT of part 2), the platen travel at the peak (RBDOUT) and the crack picture (d3plot, broken bonds)");

    s.push_str("*CONTROL_TERMINATION\n");
    card(&mut s, &heading(&["ENDTIM"]), &[field(end)]);
    s.push_str("*CONTROL_TIMESTEP\n");
    card(
        &mut s,
        &heading(&["DTINIT", "TSSFAC"]),
        &[field(0.0), field(c.numerics.dt_safety)],
    );
    s.push_str(&cards(c));

    // The DES part.
    let m = &c.material;
    s.push_str("*PART\n");
    s.push_str("rock disc (DES)\n");
    card(
        &mut s,
        &heading(&["PID", "SECID", "MID"]),
        &[int(DES), int(DES), int(DES)],
    );
    s.push_str("*SECTION_SOLID\n");
    card(&mut s, &heading(&["SECID", "ELFORM"]), &[int(DES), int(1)]);
    s.push_str("*MAT_ELASTIC\n");
    card(
        &mut s,
        &heading(&["MID", "RO", "E", "PR"]),
        &[
            int(DES),
            field(m.density_g_cm3 * 1e-6),
            field(m.youngs_modulus_gpa),
            field(m.poisson_ratio),
        ],
    );

    // The platens: rigid steel shells whose contact face (mid-surface + half the thickness)
    // is where bpmcal's platen face is.
    let p = &c.platen;
    for (pid, name) in [(TOP, "top platen"), (BOTTOM, "bottom platen")] {
        s.push_str("*PART\n");
        let _ = writeln!(s, "{name}");
        card(
            &mut s,
            &heading(&["PID", "SECID", "MID"]),
            &[int(pid), int(TOP), int(pid)],
        );
    }
    s.push_str("*SECTION_SHELL\n");
    card(&mut s, &heading(&["SECID", "ELFORM"]), &[int(TOP), int(2)]);
    card(
        &mut s,
        &heading(&["T1", "T2", "T3", "T4"]),
        &[
            field(SHELL_T),
            field(SHELL_T),
            field(SHELL_T),
            field(SHELL_T),
        ],
    );
    let both = l.moving == Moving::Both;
    for (mid, con1) in [(TOP, 6), (BOTTOM, if both { 6 } else { 7 })] {
        s.push_str("*MAT_RIGID\n");
        card(
            &mut s,
            &heading(&["MID", "RO", "E", "PR"]),
            &[
                int(mid),
                field(p.density_g_cm3 * 1e-6),
                field(p.youngs_modulus_gpa),
                field(p.poisson_ratio),
            ],
        );
        card(
            &mut s,
            &heading(&["CMO", "CON1", "CON2"]),
            &[field(1.0), field(con1 as f64), field(7.0)],
        );
        card(&mut s, &heading(&["A1", "A2", "A3", "V1", "V2", "V3"]), &[]);
    }
    s.push_str("*SET_PART_LIST\n");
    card(&mut s, &heading(&["SID"]), &[int(PLATENS)]);
    card(
        &mut s,
        &heading(&["PID1", "PID2"]),
        &[int(TOP), int(BOTTOM)],
    );

    // Loading: the top platen down at the config's speed after a linear ramp (both platens at
    // half of it with `moving = both`).
    s.push_str("*DEFINE_CURVE\n");
    card(&mut s, &heading(&["LCID"]), &[int(SPEED)]);
    for (t, y) in [(0.0, 0.0), (t_ramp, v), (2.0 * end, v)] {
        let _ = writeln!(s, "{:>20}{:>20}", short(t, 20), short(y, 20));
    }
    let moving: &[(i64, f64)] = if both {
        &[(TOP, -0.5), (BOTTOM, 0.5)]
    } else {
        &[(TOP, -1.0)]
    };
    for &(pid, sf) in moving {
        s.push_str("*BOUNDARY_PRESCRIBED_MOTION_RIGID\n");
        card(
            &mut s,
            &heading(&["PID", "DOF", "VAD", "LCID", "SF"]),
            &[int(pid), int(2), int(0), int(SPEED), field(sf)],
        );
    }

    // Output: the platen force and travel at the curve's sampling, the DES state every 0.1 mm.
    let dt = l.sample_mm / v;
    for kw in ["*DATABASE_BNDOUT", "*DATABASE_RBDOUT"] {
        s.push_str(kw);
        s.push('\n');
        card(&mut s, &heading(&["DT", "BINARY"]), &[field(dt), int(3)]);
    }
    for kw in ["*DATABASE_BINARY_D3PLOT", "*DATABASE_BINARY_DEMFOR"] {
        s.push_str(kw);
        s.push('\n');
        card(&mut s, &heading(&["DT"]), &[field(0.1 / v)]);
    }

    // Nodes and elements.
    let sp = &specimen.spheres;
    s.push_str("*NODE\n$#   nid               x               y               z      tc      rc\n");
    for (i, q) in sp.iter().enumerate() {
        let _ = writeln!(
            s,
            "{:>8}{:>16}{:>16}{:>16}{:>8}{:>8}",
            i + 1,
            short(q.pos[0], 16),
            short(q.pos[1], 16),
            short(q.pos[2], 16),
            0,
            0
        );
    }
    let (lo, hi) = extent(sp);
    let platen_nodes = sp.len() + 1;
    let mut shells = String::new();
    let mut eid = sp.len() + 1;
    let mut nid = platen_nodes;
    for (pid, y, up) in [
        (BOTTOM, specimen.faces.0 - 0.5 * SHELL_T, true),
        (TOP, specimen.faces.1 + 0.5 * SHELL_T, false),
    ] {
        let (nx, nz) = (SHELL_N, (SHELL_N / 2).max(1));
        let first = nid;
        for j in 0..=nz {
            for i in 0..=nx {
                let x = lo[0] + (hi[0] - lo[0]) * i as f64 / nx as f64;
                let z = lo[2] + (hi[2] - lo[2]) * j as f64 / nz as f64;
                let _ = writeln!(
                    s,
                    "{:>8}{:>16}{:>16}{:>16}{:>8}{:>8}",
                    nid,
                    short(x, 16),
                    short(y, 16),
                    short(z, 16),
                    0,
                    0
                );
                nid += 1;
            }
        }
        // Shell normals point into the disc: +y for the bottom platen, -y for the top one.
        for j in 0..nz {
            for i in 0..nx {
                let a = first + j * (nx + 1) + i;
                let q = [a, a + nx + 1, a + nx + 2, a + 1];
                let q = if up { q } else { [q[0], q[3], q[2], q[1]] };
                let _ = writeln!(
                    shells,
                    "{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}",
                    eid, pid, q[0], q[1], q[2], q[3]
                );
                eid += 1;
            }
        }
    }
    s.push_str("*ELEMENT_SHELL\n$#   eid     pid      n1      n2      n3      n4\n");
    s.push_str(&shells);
    // One keyword per sphere: LS-DYNA reads either form, and the 0.12.1 schema reads one
    // card per *ELEMENT_DISCRETE_SPHERE, so only this form lets the library see every sphere.
    note(
        &mut s,
        "DES spheres: NID PID MASS [kg] INERTIA [kg mm^2] RADII [mm]",
    );
    for (i, q) in sp.iter().enumerate() {
        let _ = writeln!(
            s,
            "*ELEMENT_DISCRETE_SPHERE\n{}{}{}{}{}",
            int(i as i64 + 1),
            int(DES),
            field(q.mass),
            field(q.inertia),
            field(q.radius)
        );
    }
    s.push_str("*END\n");
    s
}

/// The platens' extent in x and z: the spheres' bounding box, 20 % wider each way [mm].
fn extent(sp: &[Sphere]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for q in sp {
        for a in 0..3 {
            lo[a] = lo[a].min(q.pos[a] - q.radius);
            hi[a] = hi[a].max(q.pos[a] + q.radius);
        }
    }
    if sp.is_empty() {
        return ([-1.0; 3], [1.0; 3]);
    }
    for a in 0..3 {
        let pad = 0.2 * (hi[a] - lo[a]);
        lo[a] -= pad;
        hi[a] += pad;
    }
    (lo, hi)
}

/// A deck read into a config.
#[derive(Clone, Debug)]
pub struct Imported {
    /// The base config with every field the deck gives.
    pub config: Config,
    /// Keywords read, with the fields taken from them.
    pub read: Vec<String>,
    /// Keywords the deck has that bpmcal does not use, with how many of each.
    pub ignored: BTreeMap<String, usize>,
}

/// A stress read from a card [GPa] in MPa, rounded to the 10-character field's precision.
fn mpa(gpa: f64) -> f64 {
    (gpa * 1e12).round() / 1e9
}

/// Splits a data line into fields: comma-separated free format or fixed 10-character columns.
fn fields(line: &str) -> Vec<String> {
    if line.contains(',') {
        line.split(',').map(|f| f.trim().to_string()).collect()
    } else {
        let chars: Vec<char> = line.chars().collect();
        chars
            .chunks(10)
            .map(|c| c.iter().collect::<String>().trim().to_string())
            .collect()
    }
}

/// One data card: its line number and its fields.
type Card = (usize, Vec<String>);

/// Reads a keyword deck into `base`: `*DEFINE_DE_BOND`, `*CONTROL_DISCRETE_ELEMENT`,
/// `*DEFINE_DE_TO_SURFACE_COUPLING` (FRICS, FRICD, DAMP, SFP), the `*MAT_ELASTIC` of the DES
/// part (density, E, ν) and the sphere radii of `*ELEMENT_DISCRETE_SPHERE` (r_min, r_max).
/// Blank fields take LS-DYNA's defaults; every other keyword is named in `ignored`.
pub fn read(path: &Path, base: &Config) -> Result<Imported> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let bad = |line: usize, message: String| Error::Csv {
        path: path.to_path_buf(),
        line: Some(line as u64),
        message,
    };
    // Keywords with their data cards, comments dropped.
    let mut blocks: Vec<(usize, String, Vec<Card>)> = Vec::new();
    for (i, l) in text.lines().enumerate() {
        // A blank line is a card of defaults, as LS-DYNA reads it.
        if l.trim_start().starts_with('$') {
            continue;
        }
        if l.starts_with('*') {
            blocks.push((i + 1, l.trim().to_uppercase(), Vec::new()));
        } else if let Some(b) = blocks.last_mut() {
            b.2.push((i + 1, fields(l)));
        } else {
            return Err(bad(i + 1, "data before the first keyword".into()));
        }
    }
    let num = |card: &Card, k: usize, name: &str, default: f64| -> Result<f64> {
        match card.1.get(k).map(String::as_str).filter(|s| !s.is_empty()) {
            None => Ok(default),
            Some(s) => s
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    bad(
                        card.0,
                        format!("field {name} (column {}) is not a number: {s:?}", k + 1),
                    )
                }),
        }
    };
    let need = |cards: &[Card], n: usize, kw: &str, line: usize, what: &str| -> Result<()> {
        if cards.len() < n {
            Err(bad(
                line,
                format!("{kw} needs card {n} ({what}), the deck has {}", cards.len()),
            ))
        } else {
            Ok(())
        }
    };
    let mut c = base.clone();
    let mut read = Vec::new();
    let mut ignored = BTreeMap::new();
    let mut parts: BTreeMap<i64, i64> = BTreeMap::new(); // PID -> MID
    let mut elastic: BTreeMap<i64, (f64, f64, f64)> = BTreeMap::new();
    let mut des_pid = None;
    let mut radii = (f64::INFINITY, f64::NEG_INFINITY);
    for (line, kw, cards) in &blocks {
        let title = kw.ends_with("_TITLE") as usize;
        let cards = &cards[title.min(cards.len())..];
        let name = kw
            .split_whitespace()
            .next()
            .unwrap_or("")
            .trim_end_matches("_TITLE");
        match name {
            "*KEYWORD" | "*END" => {}
            "*DEFINE_DE_BOND" => {
                need(cards, 2, name, *line, "PBN ... MAXGAP")?;
                let (c1, c2) = (&cards[0], &cards[1]);
                let stype = num(c1, 1, "STYPE", 0.0)?;
                if ![0.0, 2.0, 3.0].contains(&stype) {
                    return Err(bad(
                        c1.0,
                        format!("field STYPE must be 0, 2 or 3, got {stype}"),
                    ));
                }
                c.bond.idist = num(c1, 3, "IDIST", 0.0)? as i32;
                c.bond.pbn = num(c2, 0, "PBN", c.bond.pbn)?;
                c.bond.pbs = num(c2, 1, "PBS", c.bond.pbs)?;
                c.bond.pbn_s = mpa(num(c2, 2, "PBN_S", c.bond.pbn_s / 1e3)?);
                c.bond.pbs_s = mpa(num(c2, 3, "PBS_S", c.bond.pbs_s / 1e3)?);
                c.bond.sfa = num(c2, 4, "SFA", 1.0)?;
                c.bond.alpha = num(c2, 5, "ALPHA", 0.0)?;
                let bendsf = num(c2, 6, "BENDSF", 1.0)?;
                c.bond.bendsf = if bendsf == 0.0 { 1.0 } else { bendsf };
                c.bond.maxgap = num(c2, 7, "MAXGAP", 1e-4)?;
                read.push(format!(
                    "{name}: IDIST, PBN, PBS, PBN_S, PBS_S, SFA, ALPHA, BENDSF, MAXGAP"
                ));
            }
            "*CONTROL_DISCRETE_ELEMENT" => {
                need(cards, 1, name, *line, "NDAMP ... SHEARK")?;
                let c1 = &cards[0];
                c.contact.ndamp = num(c1, 0, "NDAMP", 0.0)?;
                c.contact.tdamp = num(c1, 1, "TDAMP", 0.0)?;
                c.contact.fric = num(c1, 2, "FRICS", 0.0)?;
                c.contact.fricr = num(c1, 3, "FRICR", 0.0)?;
                c.contact.normk = num(c1, 4, "NORMK", 0.01)?;
                c.contact.sheark = num(c1, 5, "SHEARK", 0.2857)?;
                if let Some(c2) = cards.get(1) {
                    c.contact.ignore = (num(c2, 5, "IGNORE", 0.0)? > 0.0) as u8;
                    c.contact.parallel = (num(c2, 7, "PARALLEL", 0.0)? != 0.0) as u8;
                }
                read.push(format!(
                    "{name}: NDAMP, TDAMP, FRICS, FRICR, NORMK, SHEARK, IGNORE, PARALLEL"
                ));
            }
            "*DEFINE_DE_TO_SURFACE_COUPLING" => {
                need(cards, 2, name, *line, "FRICS, FRICD, DAMP")?;
                let c2 = &cards[1];
                c.platen.fric = num(c2, 0, "FRICS", 0.0)?;
                c.platen.fricr = num(c2, 1, "FRICD", 0.0)?;
                c.platen.damp = num(c2, 2, "DAMP", 0.0)?;
                c.platen.sfp = match cards.get(3) {
                    Some(c4) => num(c4, 0, "SFP", 1.0)?,
                    None => 1.0,
                };
                read.push(format!("{name}: FRICS, FRICD, DAMP, SFP"));
            }
            "*PART" => {
                // A heading card, then PID SECID MID.
                need(cards, 2, name, *line, "PID SECID MID")?;
                let c2 = &cards[1];
                parts.insert(
                    num(c2, 0, "PID", 0.0)? as i64,
                    num(c2, 2, "MID", 0.0)? as i64,
                );
            }
            "*MAT_ELASTIC" => {
                need(cards, 1, name, *line, "MID RO E PR")?;
                let c1 = &cards[0];
                elastic.insert(
                    num(c1, 0, "MID", 0.0)? as i64,
                    (
                        num(c1, 1, "RO", 0.0)?,
                        num(c1, 2, "E", 0.0)?,
                        num(c1, 3, "PR", 0.0)?,
                    ),
                );
            }
            "*ELEMENT_DISCRETE_SPHERE" => {
                for card in cards {
                    let pid = num(card, 1, "PID", 0.0)? as i64;
                    if *des_pid.get_or_insert(pid) != pid {
                        return Err(bad(
                            card.0,
                            format!(
                                "DES spheres of two parts ({} and {pid}): bpmcal models one rock",
                                des_pid.unwrap_or(0)
                            ),
                        ));
                    }
                    let r = num(card, 4, "RADII", 0.0)?;
                    if r <= 0.0 {
                        return Err(bad(card.0, format!("field RADII must be > 0, got {r}")));
                    }
                    radii = (radii.0.min(r), radii.1.max(r));
                }
            }
            _ => *ignored.entry(name.to_string()).or_insert(0) += 1,
        }
    }
    if !read.iter().any(|r| r.starts_with("*DEFINE_DE_BOND")) {
        return Err(Error::invalid("*DEFINE_DE_BOND", "not found in the deck").in_file(path));
    }
    if let Some(pid) = des_pid {
        c.specimen.r_min_mm = radii.0;
        c.specimen.r_max_mm = radii.1;
        read.push("*ELEMENT_DISCRETE_SPHERE: the radius range (r_min_mm, r_max_mm)".into());
        if let Some((ro, e, pr)) = parts.get(&pid).and_then(|mid| elastic.get(mid)) {
            c.material.density_g_cm3 = (ro * 1e9).round() / 1e3;
            c.material.youngs_modulus_gpa = *e;
            c.material.poisson_ratio = *pr;
            read.push(format!("*MAT_ELASTIC of DES part {pid}: RO, E, PR"));
        }
    }
    crate::model::Model::from_config(&c).map_err(|e| e.in_file(path))?;
    Ok(Imported {
        config: c,
        read,
        ignored,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn granite() -> Config {
        Config::from_toml("version = 1\n[bond]\npbn = 20.76\npbn_s = 30.0\npbs_s = 20.0\nsfa = 1.35\nalpha = 0.5\nmaxgap = -1.35\n[contact]\nnormk = 0.1\nsheark = 0.4\nfric = 0.99\nfricr = 0.98\nndamp = 0.7\ntdamp = 0.01\nignore = 1\n[platen]\nsfp = 2.5\n", Path::new("t.toml")).unwrap()
    }

    fn sphere(x: f64, r: f64) -> Sphere {
        Sphere {
            pos: [x, 0.0, 0.0],
            radius: r,
            mass: 7.901234e-5,
            inertia: 1.1e-4,
        }
    }

    fn write(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("bpmcal-k-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("deck.k");
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn fields_keep_the_most_digits_that_fit() {
        assert_eq!(short(20.76, 10), "20.76");
        assert_eq!(short(7.901234e-5, 10), "7.90123e-5");
        assert_eq!(short(2.75e-6, 9), "2.75e-6");
        assert_eq!(short(-1.35, 10), "-1.35");
        assert_eq!(short(1e20, 10), "1.0e20");
        assert_eq!(short(123.456789012, 10), "123.456789");
        assert_eq!(short(0.0, 10), "0.0");
        for v in [1.2345678e-12, -9.87654321e7, 3.0e-4, 12345.678901] {
            let s = short(v, 10);
            assert!(s.len() <= 10, "{s}");
            let back: f64 = s.parse().unwrap();
            assert!((back - v).abs() <= 5e-5 * v.abs(), "{v} -> {s}");
        }
    }

    #[test]
    fn control_card_two_has_ignore_nbuf_parallel_in_columns_six_to_eight() {
        let k = cards(&granite());
        let line = k
            .lines()
            .skip_while(|l| !l.starts_with("*CONTROL_DISCRETE_ELEMENT"))
            .filter(|l| !l.starts_with('$') && !l.starts_with('*'))
            .nth(1)
            .unwrap();
        let f = fields(line);
        assert_eq!(f[4], "", "column 5 (41-50) is unused: {line:?}");
        assert_eq!(
            (f[5].as_str(), f[6].as_str(), f[7].as_str()),
            ("1", "6", "0")
        );
    }

    #[test]
    fn a_deck_reads_back_to_its_config() {
        let mut c = granite();
        c.bond.bendsf = 0.5;
        let sp = Specimen {
            spheres: vec![sphere(0.0, 1.75), sphere(3.9, 2.0)],
            faces: (-2.0, 2.0),
        };
        let d = deck(&c, &sp);
        for l in d
            .lines()
            .skip_while(|l| !l.starts_with("*CONTROL_TERMINATION"))
        {
            if !l.starts_with('$') && !l.starts_with('*') && !l.contains(',') {
                assert!(l.len() <= 80, "{l:?}");
            }
        }
        let mut other = c.clone();
        other.bond.pbn = 1.0;
        other.platen.sfp = 1.0;
        other.contact.ignore = 0;
        other.specimen.r_min_mm = 1.0;
        other.material.youngs_modulus_gpa = 50.0;
        let back = read(&write("deck", &d), &other).unwrap();
        assert_eq!(back.config.bond, c.bond);
        assert_eq!(back.config.contact, c.contact);
        assert_eq!(back.config.platen, c.platen);
        assert_eq!(back.config.material, c.material);
        assert_eq!(
            (back.config.specimen.r_min_mm, back.config.specimen.r_max_mm),
            (1.75, 2.0)
        );
        assert!(
            back.ignored.contains_key("*NODE") && back.ignored.contains_key("*MAT_RIGID"),
            "{:?}",
            back.ignored
        );
    }

    #[test]
    fn idist_is_written_and_read_back() {
        let mut c = Config::from_toml("version = 1\n[bond]\npbn = 20.76\npbn_s = 30.0\npbs_s = 20.0\nsfa = 1.35\nmaxgap = -1.35\nidist = 2\nweibull_modulus = 5.0\n", Path::new("t.toml")).unwrap();
        let k = cards(&c);
        assert!(
            k.contains("         1         3         1         2         0         0"),
            "{k}"
        );
        assert!(k.contains("IDIST 2 with a Weibull shape of 5"), "{k}");
        let p = write("idist", &k);
        c.bond.idist = 0;
        assert_eq!(read(&p, &c).unwrap().config.bond.idist, 2);
    }

    #[test]
    fn malformed_cards_name_line_and_field() {
        let c = granite();
        let good = cards(&c);
        let bad = good.replacen("     20.76", "     2x.76", 1);
        let e = read(&write("bad", &bad), &c).unwrap_err().to_string();
        assert!(e.contains("deck.k:5:") && e.contains("PBN"), "{e}");
        let short_bond = "*KEYWORD\n*DEFINE_DE_BOND\n         1         3         1\n*END\n";
        let e = read(&write("short", short_bond), &c)
            .unwrap_err()
            .to_string();
        assert!(e.contains("needs card 2"), "{e}");
        let e = read(&write("none", "*KEYWORD\n*NODE\n*END\n"), &c)
            .unwrap_err()
            .to_string();
        assert!(e.contains("*DEFINE_DE_BOND"), "{e}");
        let stype = good.replacen(
            "         1         3         1",
            "         1         7         1",
            1,
        );
        let e = read(&write("stype", &stype), &c).unwrap_err().to_string();
        assert!(e.contains("STYPE"), "{e}");
    }
}
