//! The speed benchmark (`bpmcal bench`): wall time of one whole test, particle-steps per
//! second, the share of each stage of the step, and the peak memory of the process.
//!
//! Throughput is measured on the calling thread's rayon pool (`RAYON_NUM_THREADS`); a step
//! runs on several threads only from `World::parallel_particles` particles.

use crate::engine::world::{World, STAGES};
use crate::error::Result;
use crate::io::config::Config;
use crate::math::Real;
use crate::measure::Test;
use crate::model::Model;
use crate::protocols::{brazil, ucs};
use serde::Serialize;
use std::fmt::Write;
use std::time::Instant;

/// What one benchmark run measured.
#[derive(Clone, Debug, Serialize)]
pub struct BenchRun {
    /// Config label.
    pub name: String,
    /// The lab test run: the config's Brazilian disc or its compression cylinder.
    pub test: Test,
    /// Packing seed.
    pub seed: u64,
    /// Threads of the pool.
    pub threads: usize,
    /// Largest particle radius [mm].
    pub r_max_mm: Real,
    /// Particles.
    pub particles: usize,
    /// Bonds at the start.
    pub bonds: usize,
    /// Steps taken.
    pub steps: u64,
    /// Time step [s].
    pub dt_s: Real,
    /// Packing [s].
    pub packing_s: Real,
    /// Bonding, contact list and time step [s].
    pub setup_s: Real,
    /// Stepping [s].
    pub stepping_s: Real,
    /// Packing, setup and stepping [s].
    pub total_s: Real,
    /// Particles × steps / stepping time.
    pub particle_steps_per_s: Real,
    /// Stepping time per particle-step [ns].
    pub ns_per_particle_step: Real,
    /// Share of the stepping time in each stage, as in `world::STAGES` [%].
    pub stage_share_pct: Vec<(String, Real)>,
    /// Tensile strength (Brazilian) or UCS (compression) of a whole test, 0 for
    /// step-limited runs [MPa].
    pub strength_mpa: Real,
    /// Peak resident memory of the process so far [MiB] (Linux; 0 elsewhere).
    pub peak_rss_mib: Real,
}

/// Runs `test` of `config` on `seed`: the whole test, or `steps` steps of loading when given
/// (for throughput on large specimens).
pub fn run(
    name: &str,
    config: &Config,
    seed: u64,
    steps: Option<u64>,
    test: Test,
) -> Result<BenchRun> {
    let mut cfg = config.clone();
    cfg.seed = seed;
    let m = Model::from_config(&cfg)?;
    let t0 = Instant::now();
    let (w, packing) = match test {
        Test::Brazil => brazil::specimen(&m)?,
        Test::Ucs => ucs::specimen(&m)?,
    };
    let built = t0.elapsed().as_secs_f64();
    measure(name, &cfg, &m, (w, packing), built, steps, test)
}

/// Times `steps` steps (or the whole `test`) on a world built from `m` in `built` seconds.
fn measure(
    name: &str,
    cfg: &Config,
    m: &Model,
    (mut w, packing): (World, crate::engine::packing::PackingStats),
    built: Real,
    steps: Option<u64>,
    test: Test,
) -> Result<BenchRun> {
    let packing_s = packing.seconds;
    w.stage_times = Some(Default::default());
    let t1 = Instant::now();
    let (w, strength) = match (steps, test) {
        (None, Test::Brazil) => {
            let (r, w) = brazil::run_on(m, w, packing, t1, |_| {})?;
            (w, r.tensile_strength_mpa())
        }
        (None, Test::Ucs) => {
            let (r, w) = ucs::run_on(m, w, packing, t1, |_| {})?;
            (w, r.ucs_mpa())
        }
        (Some(n), _) => {
            w.close_platens(m.loading.velocity, m.loading.moving);
            for _ in 0..n {
                w.step(m)?;
            }
            (w, 0.0)
        }
    };
    let stepping_s = t1.elapsed().as_secs_f64();
    let times = w.stage_times.unwrap_or_default();
    let total: Real = times.iter().sum::<Real>().max(1e-12);
    let ps = w.particles.len() as Real * w.step as Real;
    Ok(BenchRun {
        name: name.to_string(),
        test,
        seed: cfg.seed,
        threads: rayon::current_num_threads(),
        r_max_mm: cfg.specimen.r_max_mm,
        particles: w.particles.len(),
        bonds: w.bonds_created,
        steps: w.step,
        dt_s: w.dt,
        packing_s,
        setup_s: built - packing_s,
        stepping_s,
        total_s: built + stepping_s,
        particle_steps_per_s: ps / stepping_s,
        ns_per_particle_step: 1e9 * stepping_s / ps,
        stage_share_pct: STAGES
            .iter()
            .zip(times)
            .map(|((_, n), t)| (n.to_string(), 100.0 * t / total))
            .collect(),
        strength_mpa: strength,
        peak_rss_mib: peak_rss_mib(),
    })
}

/// Scales `config`'s particles to the largest radius `r_max_mm` (the smallest radius and an
/// absolute MAXGAP in proportion, so the bond network keeps its coordination).
pub fn scaled(config: &Config, r_max_mm: Real) -> Config {
    let mut c = config.clone();
    let f = r_max_mm / c.specimen.r_max_mm;
    c.specimen.r_min_mm *= f;
    c.specimen.r_max_mm = r_max_mm;
    if c.bond.maxgap < 0.0 {
        c.bond.maxgap *= f;
    }
    c
}

/// The particle-size scaling study: for each radius, one specimen, `steps` loading steps on
/// each of `threads` (a pool per count; the step splits over threads from
/// `World::parallel_particles` particles).
pub fn scaling(
    name: &str,
    config: &Config,
    radii_mm: &[Real],
    threads: &[usize],
    steps: u64,
) -> Result<Vec<BenchRun>> {
    let mut out = Vec::new();
    for &r in radii_mm {
        let cfg = scaled(config, r);
        let m = Model::from_config(&cfg)?;
        let t0 = Instant::now();
        let built = crate::protocols::brazil::specimen(&m)?;
        let built_s = t0.elapsed().as_secs_f64();
        for &t in threads {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .map_err(|e| crate::error::Error::invalid("threads", e.to_string()))?;
            let run = pool.install(|| {
                measure(
                    name,
                    &cfg,
                    &m,
                    built.clone(),
                    built_s,
                    Some(steps),
                    Test::Brazil,
                )
            })?;
            out.push(run);
        }
    }
    Ok(out)
}

/// Cost per particle-step against particles, one line per thread count.
pub fn scaling_svg(path: &std::path::Path, runs: &[BenchRun]) -> Result<()> {
    let mut counts: Vec<usize> = runs.iter().map(|r| r.threads).collect();
    counts.sort();
    counts.dedup();
    let series: Vec<(String, Vec<(Real, Real)>)> = counts
        .iter()
        .map(|&t| {
            let pts = runs
                .iter()
                .filter(|r| r.threads == t)
                .map(|r| (r.particles as Real, r.ns_per_particle_step))
                .collect();
            (format!("{t} thread{}", if t == 1 { "" } else { "s" }), pts)
        })
        .collect();
    crate::io::files::xy_svg(
        path,
        "bpmcal: cost per particle-step against disc size",
        ("particles", "wall time per particle-step (ns)"),
        &series,
        true,
    )
}

/// The runs as a markdown table.
pub fn table(runs: &[BenchRun]) -> String {
    let stages: Vec<&str> = STAGES.iter().map(|s| s.1).collect();
    let mut s = format!(
        "| config | test | seed | threads | particles | bonds | steps | dt (s) | packing + setup (s) | stepping (s) | total (s) | particle-steps/s | ns per particle-step | {} | strength (MPa) | peak RSS (MiB) |\n",
        stages.join(" | ")
    );
    s.push_str(&"|---".repeat(15 + stages.len()));
    s.push_str("|\n");
    for r in runs {
        let shares: Vec<String> = r
            .stage_share_pct
            .iter()
            .map(|(_, p)| format!("{p:.1} %"))
            .collect();
        let _ = writeln!(
            s,
            "| {} | {:?} | {} | {} | {} | {} | {} | {:.3e} | {:.3} | {:.3} | {:.3} | {:.3e} | {:.0} | {} | {:.3} | {:.0} |",
            r.name,
            r.test,
            r.seed,
            r.threads,
            r.particles,
            r.bonds,
            r.steps,
            r.dt_s,
            r.packing_s + r.setup_s,
            r.stepping_s,
            r.total_s,
            r.particle_steps_per_s,
            r.ns_per_particle_step,
            shares.join(" | "),
            r.strength_mpa,
            r.peak_rss_mib
        );
    }
    s
}

/// Peak resident set size of this process [MiB], from /proc/self/status (0 if unknown).
pub fn peak_rss_mib() -> Real {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<Real>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}
