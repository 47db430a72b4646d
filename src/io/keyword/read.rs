//! A deck read back into a config: the fields bpmcal uses, from any cards it understands.

use crate::error::{Error, Result};
use crate::io::config::Config;
use std::collections::BTreeMap;
use std::path::Path;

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
pub(super) fn fields(line: &str) -> Vec<String> {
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
