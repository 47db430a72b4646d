//! The whole test as a deck: the specimen's spheres, the platens, the loading and the output
//! around the cards of `super::cards`.

use super::{
    card, cards, field, heading, int, note, readings, short, BOTTOM, DES, PLATENS, SHELL_N,
    SHELL_T, SPEED, TOP,
};
use crate::io::config::{Config, Moving};
use std::fmt::Write as _;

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

    controls(&mut s, c, end);
    des_part(&mut s, c);
    platens(&mut s, c);
    loading(&mut s, c, t_ramp, end);
    output(&mut s, c);
    geometry(&mut s, specimen);
    s.push_str("*END\n");
    s
}

/// Termination, time step and the contact and bond cards.
fn controls(s: &mut String, c: &Config, end: f64) {
    s.push_str("*CONTROL_TERMINATION\n");
    card(s, &heading(&["ENDTIM"]), &[field(end)]);
    s.push_str("*CONTROL_TIMESTEP\n");
    card(
        s,
        &heading(&["DTINIT", "TSSFAC"]),
        &[field(0.0), field(c.numerics.dt_safety)],
    );
    s.push_str(&cards(c));
}

/// The DES part.
fn des_part(s: &mut String, c: &Config) {
    let m = &c.material;
    s.push_str("*PART\n");
    s.push_str("rock disc (DES)\n");
    card(
        s,
        &heading(&["PID", "SECID", "MID"]),
        &[int(DES), int(DES), int(DES)],
    );
    s.push_str("*SECTION_SOLID\n");
    card(s, &heading(&["SECID", "ELFORM"]), &[int(DES), int(1)]);
    s.push_str("*MAT_ELASTIC\n");
    card(
        s,
        &heading(&["MID", "RO", "E", "PR"]),
        &[
            int(DES),
            field(m.density_g_cm3 * 1e-6),
            field(m.youngs_modulus_gpa),
            field(m.poisson_ratio),
        ],
    );
}

/// The platens: rigid steel shells whose contact face (mid-surface + half the thickness)
/// is where bpmcal's platen face is.
fn platens(s: &mut String, c: &Config) {
    let p = &c.platen;
    for (pid, name) in [(TOP, "top platen"), (BOTTOM, "bottom platen")] {
        s.push_str("*PART\n");
        let _ = writeln!(s, "{name}");
        card(
            s,
            &heading(&["PID", "SECID", "MID"]),
            &[int(pid), int(TOP), int(pid)],
        );
    }
    s.push_str("*SECTION_SHELL\n");
    card(s, &heading(&["SECID", "ELFORM"]), &[int(TOP), int(2)]);
    card(
        s,
        &heading(&["T1", "T2", "T3", "T4"]),
        &[
            field(SHELL_T),
            field(SHELL_T),
            field(SHELL_T),
            field(SHELL_T),
        ],
    );
    let both = c.loading.moving == Moving::Both;
    for (mid, con1) in [(TOP, 6), (BOTTOM, if both { 6 } else { 7 })] {
        s.push_str("*MAT_RIGID\n");
        card(
            s,
            &heading(&["MID", "RO", "E", "PR"]),
            &[
                int(mid),
                field(p.density_g_cm3 * 1e-6),
                field(p.youngs_modulus_gpa),
                field(p.poisson_ratio),
            ],
        );
        card(
            s,
            &heading(&["CMO", "CON1", "CON2"]),
            &[field(1.0), field(con1 as f64), field(7.0)],
        );
        card(s, &heading(&["A1", "A2", "A3", "V1", "V2", "V3"]), &[]);
    }
    s.push_str("*SET_PART_LIST\n");
    card(s, &heading(&["SID"]), &[int(PLATENS)]);
    card(s, &heading(&["PID1", "PID2"]), &[int(TOP), int(BOTTOM)]);
}

/// Loading: the top platen down at the config's speed after a linear ramp (both platens at
/// half of it with `moving = both`).
fn loading(s: &mut String, c: &Config, t_ramp: f64, end: f64) {
    let l = &c.loading;
    let v = l.velocity_m_s;
    let both = l.moving == Moving::Both;
    s.push_str("*DEFINE_CURVE\n");
    card(s, &heading(&["LCID"]), &[int(SPEED)]);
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
            s,
            &heading(&["PID", "DOF", "VAD", "LCID", "SF"]),
            &[int(pid), int(2), int(0), int(SPEED), field(sf)],
        );
    }
}

/// Output: the platen force and travel at the curve's sampling, the DES state every 0.1 mm.
fn output(s: &mut String, c: &Config) {
    let l = &c.loading;
    let v = l.velocity_m_s;
    let dt = l.sample_mm / v;
    for kw in ["*DATABASE_BNDOUT", "*DATABASE_RBDOUT"] {
        s.push_str(kw);
        s.push('\n');
        card(s, &heading(&["DT", "BINARY"]), &[field(dt), int(3)]);
    }
    for kw in ["*DATABASE_BINARY_D3PLOT", "*DATABASE_BINARY_DEMFOR"] {
        s.push_str(kw);
        s.push('\n');
        card(s, &heading(&["DT"]), &[field(0.1 / v)]);
    }
}

/// Nodes and elements.
fn geometry(s: &mut String, specimen: &Specimen) {
    let sp = &specimen.spheres;
    s.push_str("*NODE\n$#   nid               x               y               z      tc      rc\n");
    for (i, q) in sp.iter().enumerate() {
        node(s, i + 1, q.pos);
    }
    let (lo, hi) = extent(sp);
    let mut shells = String::new();
    let mut eid = sp.len() + 1;
    let mut nid = sp.len() + 1;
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
                node(s, nid, [x, y, z]);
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
        s,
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
}

/// A `*NODE` card: id and position [mm], no constraints.
fn node(s: &mut String, id: usize, p: [f64; 3]) {
    let _ = writeln!(
        s,
        "{id:>8}{:>16}{:>16}{:>16}{:>8}{:>8}",
        short(p[0], 16),
        short(p[1], 16),
        short(p[2], 16),
        0,
        0
    );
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
