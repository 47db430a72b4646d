//! LS-DYNA keyword cards: `*DEFINE_DE_BOND` and `*CONTROL_DISCRETE_ELEMENT` written in fixed
//! 10-character fields, ready to paste into a deck, and read back from a `.k` file.
//!
//! Cards are written in the consistent unit system mm, ms, kg, kN (stress in GPa), the one
//! the study's MAXGAP = -1.3 (mm) implies; a bpmcal config keeps PBN in GPa and the
//! strengths in MPa, so PBN_S and PBS_S are divided by 1000 on the way out.

use crate::error::{Error, Result};
use crate::io::config::Config;
use std::fmt::Write as _;
use std::path::Path;

fn field(v: f64) -> String {
    let s = if v == 0.0 {
        "0.0".to_string()
    } else if v.abs() >= 1e-3 && v.abs() < 1e6 {
        let mut s = format!("{v:.7}");
        while s.ends_with('0') && !s.ends_with(".0") {
            s.pop();
        }
        s
    } else {
        format!("{v:.3e}")
    };
    format!("{:>10}", &s[..s.len().min(10)])
}

fn int(v: i64) -> String {
    format!("{v:>10}")
}

/// The two cards for `c`, DES part set `sid`.
pub fn cards(c: &Config, sid: i64) -> String {
    let b = &c.bond;
    let k = &c.contact;
    let mut s = String::from("$ bpmcal: units mm, ms, kg, kN (stress GPa)\n*DEFINE_DE_BOND\n");
    s.push_str("$      SID     STYPE    BDFORM     IDIST     MAXCN    BINARY\n");
    let _ = writeln!(
        s,
        "{}{}{}{}{}{}",
        int(sid),
        int(2),
        int(1),
        int(b.idist as i64),
        int(0),
        int(0)
    );
    match b.idist {
        1 => {
            let _ = writeln!(s, "$ bpmcal: IDIST 1 with a CoV of {} on PBN_S and PBS_S, one factor per bond; the card carrying the spread is not in the stored schema", b.strength_cov);
        }
        2 => {
            let _ = writeln!(s, "$ bpmcal: IDIST 2 with Weibull shape {} on PBN_S and PBS_S (the scales), one factor per bond; the card carrying the shape is not in the stored schema", b.weibull_modulus);
        }
        _ => {}
    }
    if b.size_exponent != 0.0 || b.rate_coefficient != 0.0 {
        s.push_str("$ bpmcal: PBN_S and PBS_S below are before the size and rate factors, which are no LS-DYNA fields\n");
    }
    s.push_str(
        "$      PBN       PBS      PBNS      PBSS       SFA     ALPHA    BENDSF    MAXGAP\n",
    );
    let _ = writeln!(
        s,
        "{}{}{}{}{}{}{}{}",
        field(b.pbn),
        field(b.pbs),
        field(b.pbn_s / 1e3),
        field(b.pbs_s / 1e3),
        field(b.sfa),
        field(b.alpha),
        field(b.bendsf),
        field(b.maxgap)
    );
    s.push_str("*CONTROL_DISCRETE_ELEMENT\n");
    s.push_str(
        "$    NDAMP     TDAMP      FRIC     FRICR     NORMK    SHEARK       CAP     MXNSC\n",
    );
    let _ = writeln!(
        s,
        "{}{}{}{}{}{}{}{}",
        field(k.ndamp),
        field(k.tdamp),
        field(k.fric),
        field(k.fricr),
        field(k.normk),
        field(k.sheark),
        int(0),
        int(0)
    );
    s.push_str("$    GAMMA       VOL       ANG       GAP    IGNORE      NBUF  PARALLEL\n");
    let _ = writeln!(
        s,
        "{}{}{}{}{}{}{}",
        field(0.0),
        field(0.0),
        field(0.0),
        field(0.0),
        int(k.ignore as i64),
        int(6),
        int(k.parallel as i64)
    );
    let p = &c.platen;
    let _ = writeln!(
        s,
        "$ bpmcal: platen coupling (*DEFINE_DE_TO_SURFACE_COUPLING, not written as a card yet): SFP {}, FRICS {}, DAMP {}",
        p.sfp, p.fric, p.damp
    );
    if c.test_system.compliance_mm_per_kn != 0.0 {
        let _ = writeln!(
            s,
            "$ bpmcal: machine compliance {} mm/kN added to the platen travel (no LS-DYNA field)",
            c.test_system.compliance_mm_per_kn
        );
    }
    s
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

/// Reads `*DEFINE_DE_BOND` and `*CONTROL_DISCRETE_ELEMENT` from a deck into `base`
/// (units mm, ms, kg, kN: PBN in GPa, PBN_S and PBS_S in GPa). Blank fields keep LS-DYNA's defaults.
pub fn read(path: &Path, base: &Config) -> Result<Config> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut c = base.clone();
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim_start().starts_with('$'))
        .peekable();
    let (mut bond, mut control) = (false, false);
    while let Some((_, l)) = lines.next() {
        let kw = l.trim().to_uppercase();
        if !kw.starts_with('*') {
            continue;
        }
        let mut data = |n: usize| -> Result<Vec<(usize, Vec<String>)>> {
            let mut out = Vec::new();
            for _ in 0..n {
                match lines.peek() {
                    Some((i, l)) if !l.trim_start().starts_with('*') => {
                        out.push((*i + 1, fields(l)));
                        lines.next();
                    }
                    _ => break,
                }
            }
            Ok(out)
        };
        let num =
            |card: &(usize, Vec<String>), k: usize, name: &str, default: f64| -> Result<f64> {
                match card.1.get(k).map(String::as_str).filter(|s| !s.is_empty()) {
                    None => Ok(default),
                    Some(s) => s.parse::<f64>().map_err(|_| Error::Csv {
                        path: path.to_path_buf(),
                        line: Some(card.0 as u64),
                        message: format!("field {name} (column {}) is not a number: {s:?}", k + 1),
                    }),
                }
            };
        if kw.starts_with("*DEFINE_DE_BOND") && !kw.starts_with("*DEFINE_DE_BOND_OVERRIDE") {
            let cards = data(2)?;
            if let Some(card1) = cards.first() {
                c.bond.idist = num(card1, 3, "IDIST", 0.0)? as i32;
            }
            let card = cards.get(1).ok_or_else(|| Error::Csv {
                path: path.to_path_buf(),
                line: None,
                message: "*DEFINE_DE_BOND needs card 2 (PBN ... MAXGAP)".into(),
            })?;
            c.bond.pbn = num(card, 0, "PBN", c.bond.pbn)?;
            c.bond.pbs = num(card, 1, "PBS", c.bond.pbs)?;
            c.bond.pbn_s = mpa(num(card, 2, "PBN_S", c.bond.pbn_s / 1e3)?);
            c.bond.pbs_s = mpa(num(card, 3, "PBS_S", c.bond.pbs_s / 1e3)?);
            c.bond.sfa = num(card, 4, "SFA", 1.0)?;
            c.bond.alpha = num(card, 5, "ALPHA", 0.0)?;
            c.bond.bendsf = num(card, 6, "BENDSF", 1.0)?;
            c.bond.maxgap = num(card, 7, "MAXGAP", 1e-4)?;
            bond = true;
        } else if kw.starts_with("*CONTROL_DISCRETE_ELEMENT") {
            let cards = data(2)?;
            let card = cards.first().ok_or_else(|| Error::Csv {
                path: path.to_path_buf(),
                line: None,
                message: "*CONTROL_DISCRETE_ELEMENT needs card 1".into(),
            })?;
            c.contact.ndamp = num(card, 0, "NDAMP", 0.0)?;
            c.contact.tdamp = num(card, 1, "TDAMP", 0.0)?;
            c.contact.fric = num(card, 2, "FRIC", 0.0)?;
            c.contact.fricr = num(card, 3, "FRICR", 0.0)?;
            c.contact.normk = num(card, 4, "NORMK", 0.01)?;
            c.contact.sheark = num(card, 5, "SHEARK", 0.2857)?;
            if let Some(card2) = cards.get(1) {
                c.contact.ignore = num(card2, 4, "IGNORE", 0.0)? as u8;
                c.contact.parallel = num(card2, 6, "PARALLEL", 0.0)? as u8;
            }
            control = true;
        }
    }
    if !bond {
        return Err(Error::invalid("*DEFINE_DE_BOND", "not found in the deck").in_file(path));
    }
    let _ = control;
    crate::model::Model::from_config(&c).map_err(|e| e.in_file(path))?;
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cards_have_ten_character_fields_and_read_back() {
        let mut c = Config::from_toml("version = 1\n[bond]\npbn = 20.76\npbn_s = 30.0\npbs_s = 20.0\nsfa = 1.35\nalpha = 0.5\nmaxgap = -1.35\n[contact]\nnormk = 0.1\nsheark = 0.4\nfric = 0.99\nfricr = 0.98\nndamp = 0.7\ntdamp = 0.01\n", Path::new("t.toml")).unwrap();
        let k = cards(&c, 1);
        for l in k
            .lines()
            .filter(|l| !l.starts_with('$') && !l.starts_with('*'))
        {
            assert_eq!(l.len() % 10, 0, "{l:?}");
        }
        assert!(
            k.contains(
                "     20.76      0.25      0.03      0.02      1.35       0.5       1.0     -1.35"
            ),
            "{k}"
        );
        let dir = std::env::temp_dir().join(format!("bpmcal-k-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("deck.k");
        std::fs::write(&p, &k).unwrap();
        let base = c.clone();
        c.bond.pbn = 1.0;
        let back = read(&p, &c).unwrap();
        assert_eq!(back.bond, base.bond);
        assert_eq!(back.contact, base.contact);
    }

    #[test]
    fn idist_is_written_and_read_back() {
        let mut c = Config::from_toml("version = 1\n[bond]\npbn = 20.76\npbn_s = 30.0\npbs_s = 20.0\nsfa = 1.35\nmaxgap = -1.35\nidist = 2\nweibull_modulus = 5.0\n", Path::new("t.toml")).unwrap();
        let k = cards(&c, 1);
        assert!(
            k.contains("         1         2         1         2         0         0"),
            "{k}"
        );
        assert!(k.contains("IDIST 2 with Weibull shape 5"), "{k}");
        let dir = std::env::temp_dir().join(format!("bpmcal-k-idist-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("deck.k");
        std::fs::write(&p, &k).unwrap();
        c.bond.idist = 0;
        assert_eq!(read(&p, &c).unwrap().bond.idist, 2);
    }
}
