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

use crate::io::config::Config;
use crate::readings::{BondDamping, BondLength, BondRadius, GapRule, PlatenStiffness};
use std::fmt::Write as _;

mod deck;
mod read;

pub use deck::{deck, Specimen, Sphere};
pub use read::{read, Imported};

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
    let mut s = String::new();
    bond_card(&mut s, c);
    contact_card(&mut s, c);
    coupling_card(&mut s, c);
    s
}

/// `*DEFINE_DE_BOND`, with notes on what LS-DYNA's fields cannot carry.
fn bond_card(s: &mut String, c: &Config) {
    let b = &c.bond;
    s.push_str("*DEFINE_DE_BOND\n");
    if b.idist != 0 {
        card(
            s,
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
        note(s, &format!("bpmcal: IDIST {} with {spread} on PBN_S and PBS_S, one factor per bond; the card carrying the spread is in no schema bpmcal has (IDIST itself is a newer-manual field)", b.idist));
    } else {
        card(
            s,
            &heading(&["SID", "STYPE", "BDFORM"]),
            &[int(DES), int(3), int(1)],
        );
    }
    if b.size_exponent != 0.0 || b.rate_coefficient != 0.0 {
        note(s, "bpmcal: PBN_S and PBS_S are before the size and rate factors, which are no LS-DYNA fields");
    }
    let bendsf = if b.bendsf == 1.0 {
        blank()
    } else {
        field(b.bendsf)
    };
    if b.bendsf != 1.0 {
        note(s, "bpmcal: BENDSF (column 7) is a newer-manual field; older generations leave the column unused");
    }
    card(
        s,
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
}

/// `*CONTROL_DISCRETE_ELEMENT`.
fn contact_card(s: &mut String, c: &Config) {
    let k = &c.contact;
    s.push_str("*CONTROL_DISCRETE_ELEMENT\n");
    card(
        s,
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
        s,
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
}

/// `*DEFINE_DE_TO_SURFACE_COUPLING` of the DES part to the platen part set.
fn coupling_card(s: &mut String, c: &Config) {
    let p = &c.platen;
    s.push_str("*DEFINE_DE_TO_SURFACE_COUPLING\n");
    card(
        s,
        &heading(&["SLAVE", "MASTER", "STYPE", "MTYPE"]),
        &[int(DES), int(PLATENS), int(3), int(0)],
    );
    card(
        s,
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
        s,
        &heading(&["W1", "W2", "W3", "W4", "W5", "W6", "W7", "W8"]),
        &[],
    );
    card(
        s,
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
    if t.closure_mm != 0.0 || t.compliance_mm_per_kn != 0.0 || t.plateau_mm != 0.0 {
        v.push(format!(
            "test system: seating {} mm over {} kN, a plateau of {} mm at {} kN and compliance {} mm/kN are added to the platen travel in post-processing; no card carries them",
            t.closure_mm, t.closure_kn, t.plateau_mm, t.plateau_kn, t.compliance_mm_per_kn
        ));
    }
    v.push("the run: bpmcal stops at the loading.stop_fraction drop after the peak; the deck runs to the travel cap".into());
    v
}

#[cfg(test)]
mod tests {
    use super::read::fields;
    use super::*;
    use std::path::Path;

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
