//! The batch's shards, merge, baseline and tables on constructed summaries.

use super::*;

#[test]
fn shards_cover_every_name_once_and_ignore_the_other_names() {
    let names: Vec<String> = (0..200).map(|i| format!("rock{i}")).collect();
    for n in 1..6 {
        for name in &names {
            let owners = (1..=n).filter(|&k| Shard { k, n }.holds(name)).count();
            assert_eq!(owners, 1, "{name} in {owners} of {n} shards");
        }
    }
    // Sizes are near even for many names.
    let four: Vec<usize> = (1..=4)
        .map(|k| names.iter().filter(|x| Shard { k, n: 4 }.holds(x)).count())
        .collect();
    assert!(four.iter().all(|&c| (30..=70).contains(&c)), "{four:?}");
    assert_eq!(Shard::parse("2/3").unwrap(), Shard { k: 2, n: 3 });
    for bad in ["0/3", "4/3", "3", "a/b", "1/0", ""] {
        let e = Shard::parse(bad).unwrap_err().to_string();
        assert!(e.contains("--shard") && e.contains("K/N"), "{bad}: {e}");
    }
}

fn row(name: &str, pbn: f64, status: Status) -> Row {
    Row {
        dataset: name.into(),
        campaign: "default".into(),
        status,
        params: BTreeMap::from([("bond.pbn".to_string(), pbn)]),
        measures: BTreeMap::from([("tensile_strength_mpa".to_string(), 9.0)]),
        held_out: BTreeMap::new(),
        failure_mode: "central".into(),
        simulations: 6,
        wall_s: 1.0,
        stop_reason: "targets-met".into(),
        error: None,
    }
}

fn shard(k: usize, n: usize, names: &[&str]) -> Summary {
    let all: Vec<String> = ["a", "b", "c", "d"].iter().map(|s| s.to_string()).collect();
    let sh = Shard { k, n };
    Summary {
        version: 1,
        shard: sh,
        datasets: all,
        rows: names
            .iter()
            .filter(|x| sh.holds(x))
            .map(|x| row(x, 10.0, Status::Met))
            .collect(),
    }
}

#[test]
fn merge_needs_every_shard_exactly_once() {
    let names = ["a", "b", "c", "d"];
    let parts: Vec<(PathBuf, Summary)> = (1..=3)
        .map(|k| (PathBuf::from(format!("s{k}")), shard(k, 3, &names)))
        .collect();
    let m = merge(&parts).unwrap();
    assert_eq!(m.shard, Shard::ALL);
    assert_eq!(
        m.rows
            .iter()
            .map(|r| r.dataset.as_str())
            .collect::<Vec<_>>(),
        names
    );
    let twice = vec![parts[0].clone(), parts[0].clone(), parts[1].clone()];
    assert!(merge(&twice)
        .unwrap_err()
        .to_string()
        .contains("given twice"));
    let short = vec![parts[0].clone(), parts[2].clone()];
    assert!(merge(&short)
        .unwrap_err()
        .to_string()
        .contains("shard 2/3 missing"));
    let mixed = vec![parts[0].clone(), (PathBuf::from("x"), shard(2, 2, &names))];
    assert!(merge(&mixed)
        .unwrap_err()
        .to_string()
        .contains("different splits"));
}

#[test]
fn a_moved_parameter_a_changed_status_and_a_lost_row_are_regressions() {
    let base = Summary {
        version: 1,
        shard: Shard::ALL,
        datasets: vec!["a".into(), "b".into(), "c".into()],
        rows: vec![
            row("a", 10.0, Status::Met),
            row("b", 10.0, Status::Met),
            row("c", 10.0, Status::Met),
        ],
    };
    assert!(compare(&base, &base, 0.01).is_empty());
    let mut now = base.clone();
    now.rows[0].params.insert("bond.pbn".into(), 10.05);
    now.rows[1].status = Status::NotMet;
    now.rows.remove(2);
    let regs = compare(&now, &base, 0.01);
    let what: Vec<(&str, &str)> = regs
        .iter()
        .map(|g| (g.dataset.as_str(), g.what.as_str()))
        .collect();
    assert_eq!(what, vec![("b", "status"), ("c", "missing")]);
    assert_eq!(exit_code(&now, &regs), 1);
    let regs = compare(&now, &base, 0.001);
    assert!(regs
        .iter()
        .any(|g| g.dataset == "a" && g.what == "bond.pbn"));
    // A shard's summary is compared only on its own datasets.
    let part = Summary {
        shard: Shard { k: 1, n: 2 },
        rows: base
            .rows
            .iter()
            .filter(|r| Shard { k: 1, n: 2 }.holds(&r.dataset))
            .cloned()
            .collect(),
        ..base.clone()
    };
    assert!(compare(&part, &base, 0.01).is_empty());
    assert_eq!(exit_code(&base, &[]), 0);
}
