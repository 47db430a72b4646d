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

/// The deck being read: its path for errors, and what its cards gave so far.
struct Reader<'a> {
    path: &'a Path,
    c: Config,
    read: Vec<String>,
    ignored: BTreeMap<String, usize>,
    /// PID -> MID.
    parts: BTreeMap<i64, i64>,
    /// MID -> (RO, E, PR).
    elastic: BTreeMap<i64, (f64, f64, f64)>,
    des_pid: Option<i64>,
    radii: (f64, f64),
}

impl Reader<'_> {
    fn bad(&self, line: usize, message: String) -> Error {
        Error::Csv {
            path: self.path.to_path_buf(),
            line: Some(line as u64),
            message,
        }
    }

    /// Field `k` of `card` as a number, `default` where blank.
    fn num(&self, card: &Card, k: usize, name: &str, default: f64) -> Result<f64> {
        match card.1.get(k).map(String::as_str).filter(|s| !s.is_empty()) {
            None => Ok(default),
            Some(s) => s
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    self.bad(
                        card.0,
                        format!("field {name} (column {}) is not a number: {s:?}", k + 1),
                    )
                }),
        }
    }

    /// At least `n` cards after keyword `kw` (at `line`).
    fn need(&self, cards: &[Card], n: usize, kw: &str, line: usize, what: &str) -> Result<()> {
        if cards.len() < n {
            Err(self.bad(
                line,
                format!("{kw} needs card {n} ({what}), the deck has {}", cards.len()),
            ))
        } else {
            Ok(())
        }
    }

    /// Keyword `name` at `line` with its data `cards`.
    fn keyword(&mut self, name: &str, line: usize, cards: &[Card]) -> Result<()> {
        match name {
            "*KEYWORD" | "*END" => {}
            "*DEFINE_DE_BOND" => self.bond(name, line, cards)?,
            "*CONTROL_DISCRETE_ELEMENT" => self.contact(name, line, cards)?,
            "*DEFINE_DE_TO_SURFACE_COUPLING" => {
                self.need(cards, 2, name, line, "FRICS, FRICD, DAMP")?;
                let c2 = &cards[1];
                self.c.platen.fric = self.num(c2, 0, "FRICS", 0.0)?;
                self.c.platen.fricr = self.num(c2, 1, "FRICD", 0.0)?;
                self.c.platen.damp = self.num(c2, 2, "DAMP", 0.0)?;
                self.c.platen.sfp = match cards.get(3) {
                    Some(c4) => self.num(c4, 0, "SFP", 1.0)?,
                    None => 1.0,
                };
                self.read.push(format!("{name}: FRICS, FRICD, DAMP, SFP"));
            }
            "*PART" => {
                // A heading card, then PID SECID MID.
                self.need(cards, 2, name, line, "PID SECID MID")?;
                let c2 = &cards[1];
                let pid = self.num(c2, 0, "PID", 0.0)? as i64;
                let mid = self.num(c2, 2, "MID", 0.0)? as i64;
                self.parts.insert(pid, mid);
            }
            "*MAT_ELASTIC" => {
                self.need(cards, 1, name, line, "MID RO E PR")?;
                let c1 = &cards[0];
                let mid = self.num(c1, 0, "MID", 0.0)? as i64;
                let values = (
                    self.num(c1, 1, "RO", 0.0)?,
                    self.num(c1, 2, "E", 0.0)?,
                    self.num(c1, 3, "PR", 0.0)?,
                );
                self.elastic.insert(mid, values);
            }
            "*ELEMENT_DISCRETE_SPHERE" => self.spheres(cards)?,
            _ => *self.ignored.entry(name.to_string()).or_insert(0) += 1,
        }
        Ok(())
    }

    fn bond(&mut self, name: &str, line: usize, cards: &[Card]) -> Result<()> {
        self.need(cards, 2, name, line, "PBN ... MAXGAP")?;
        let (c1, c2) = (&cards[0], &cards[1]);
        let stype = self.num(c1, 1, "STYPE", 0.0)?;
        if ![0.0, 2.0, 3.0].contains(&stype) {
            return Err(self.bad(c1.0, format!("field STYPE must be 0, 2 or 3, got {stype}")));
        }
        let b = self.c.bond.clone();
        let mut n = b.clone();
        n.idist = self.num(c1, 3, "IDIST", 0.0)? as i32;
        n.pbn = self.num(c2, 0, "PBN", b.pbn)?;
        n.pbs = self.num(c2, 1, "PBS", b.pbs)?;
        n.pbn_s = mpa(self.num(c2, 2, "PBN_S", b.pbn_s / 1e3)?);
        n.pbs_s = mpa(self.num(c2, 3, "PBS_S", b.pbs_s / 1e3)?);
        n.sfa = self.num(c2, 4, "SFA", 1.0)?;
        n.alpha = self.num(c2, 5, "ALPHA", 0.0)?;
        let bendsf = self.num(c2, 6, "BENDSF", 1.0)?;
        n.bendsf = if bendsf == 0.0 { 1.0 } else { bendsf };
        n.maxgap = self.num(c2, 7, "MAXGAP", 1e-4)?;
        self.c.bond = n;
        self.read.push(format!(
            "{name}: IDIST, PBN, PBS, PBN_S, PBS_S, SFA, ALPHA, BENDSF, MAXGAP"
        ));
        Ok(())
    }

    fn contact(&mut self, name: &str, line: usize, cards: &[Card]) -> Result<()> {
        self.need(cards, 1, name, line, "NDAMP ... SHEARK")?;
        let c1 = &cards[0];
        let mut k = self.c.contact.clone();
        k.ndamp = self.num(c1, 0, "NDAMP", 0.0)?;
        k.tdamp = self.num(c1, 1, "TDAMP", 0.0)?;
        k.fric = self.num(c1, 2, "FRICS", 0.0)?;
        k.fricr = self.num(c1, 3, "FRICR", 0.0)?;
        k.normk = self.num(c1, 4, "NORMK", 0.01)?;
        k.sheark = self.num(c1, 5, "SHEARK", 0.2857)?;
        if let Some(c2) = cards.get(1) {
            k.ignore = (self.num(c2, 5, "IGNORE", 0.0)? > 0.0) as u8;
            k.parallel = (self.num(c2, 7, "PARALLEL", 0.0)? != 0.0) as u8;
        }
        self.c.contact = k;
        self.read.push(format!(
            "{name}: NDAMP, TDAMP, FRICS, FRICR, NORMK, SHEARK, IGNORE, PARALLEL"
        ));
        Ok(())
    }

    /// The spheres' radius range; all of one part.
    fn spheres(&mut self, cards: &[Card]) -> Result<()> {
        for card in cards {
            let pid = self.num(card, 1, "PID", 0.0)? as i64;
            let first = *self.des_pid.get_or_insert(pid);
            if first != pid {
                return Err(self.bad(
                    card.0,
                    format!("DES spheres of two parts ({first} and {pid}): bpmcal models one rock"),
                ));
            }
            let r = self.num(card, 4, "RADII", 0.0)?;
            if r <= 0.0 {
                return Err(self.bad(card.0, format!("field RADII must be > 0, got {r}")));
            }
            self.radii = (self.radii.0.min(r), self.radii.1.max(r));
        }
        Ok(())
    }
}

/// Reads a keyword deck into `base`: `*DEFINE_DE_BOND`, `*CONTROL_DISCRETE_ELEMENT`,
/// `*DEFINE_DE_TO_SURFACE_COUPLING` (FRICS, FRICD, DAMP, SFP), the `*MAT_ELASTIC` of the DES
/// part (density, E, ν) and the sphere radii of `*ELEMENT_DISCRETE_SPHERE` (r_min, r_max).
/// Blank fields take LS-DYNA's defaults; every other keyword is named in `ignored`.
pub fn read(path: &Path, base: &Config) -> Result<Imported> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut r = Reader {
        path,
        c: base.clone(),
        read: Vec::new(),
        ignored: BTreeMap::new(),
        parts: BTreeMap::new(),
        elastic: BTreeMap::new(),
        des_pid: None,
        radii: (f64::INFINITY, f64::NEG_INFINITY),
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
            return Err(r.bad(i + 1, "data before the first keyword".into()));
        }
    }
    for (line, kw, cards) in &blocks {
        let title = kw.ends_with("_TITLE") as usize;
        let cards = &cards[title.min(cards.len())..];
        let name = kw
            .split_whitespace()
            .next()
            .unwrap_or("")
            .trim_end_matches("_TITLE");
        r.keyword(name, *line, cards)?;
    }
    if !r.read.iter().any(|x| x.starts_with("*DEFINE_DE_BOND")) {
        return Err(Error::invalid("*DEFINE_DE_BOND", "not found in the deck").in_file(path));
    }
    let mut c = r.c;
    let mut read = r.read;
    if let Some(pid) = r.des_pid {
        c.specimen.r_min_mm = r.radii.0;
        c.specimen.r_max_mm = r.radii.1;
        read.push("*ELEMENT_DISCRETE_SPHERE: the radius range (r_min_mm, r_max_mm)".into());
        if let Some((ro, e, pr)) = r.parts.get(&pid).and_then(|mid| r.elastic.get(mid)) {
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
        ignored: r.ignored,
    })
}
