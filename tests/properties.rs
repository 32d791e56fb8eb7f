//! Property tests of study files (issue 8, part 5): expansion agrees with a
//! naive nested loop, and the parser never panics and always says where.

use std::collections::BTreeMap;
use std::path::Path;

use armsweep_study::params::Value;
use armsweep_study::parse;
use proptest::prelude::*;

/// Parameters whose every value in the pools below is valid for planar2r.
const POOL: &[(&str, f64, f64)] = &[
    // name, first value, step
    ("payload_error", 0.0, 0.05),
    ("trajectory.omega", 0.5, 0.25),
    ("control.q1_position", 0.5, 0.5),
    ("motor.gear_ratio", 10.0, 5.0),
    ("robot.payload", 0.0, 0.25),
    ("motor.vmax", 20.0, 4.0),
    ("control.q1_velocity", 0.25, 0.25),
    ("plant.friction", 0.0, 0.01),
    ("control.q2", 0.0, 1e-6),
];

/// One generated study: grid axes, zip groups (equal lengths), an optional
/// sampled parameter, an optional filter on a grid axis.
#[derive(Clone, Debug)]
struct Shape {
    grid: Vec<(usize, Vec<u32>)>,
    zips: Vec<Vec<(usize, Vec<u32>)>>,
    sample: Option<(usize, u64, bool)>,
    filter: Option<u32>,
}

fn value(param: usize, k: u32) -> f64 {
    let (_, first, step) = POOL[param];
    first + step * k as f64
}

/// Distinct values of 0..8, `len` of them, in random order.
fn distinct(len: std::ops::RangeInclusive<usize>) -> impl Strategy<Value = Vec<u32>> {
    prop::sample::subsequence((0u32..8).collect::<Vec<_>>(), len).prop_shuffle()
}

fn shape() -> impl Strategy<Value = Shape> {
    // A permutation of the pool decides which parameter goes where.
    (
        Just((0..POOL.len()).collect::<Vec<_>>()).prop_shuffle(),
        0usize..=3,
        // Grid axes hold distinct values, and each zip's rows differ (its
        // first axis's values are distinct): repeats are refused (issue 19).
        prop::collection::vec(distinct(1..=4), 3),
        0usize..=2,
        1usize..=3,
        prop::collection::vec(prop::collection::vec(0u32..8, 3), 4),
        prop::collection::vec(distinct(3..=3), 2),
        prop::option::of((1u64..=6, any::<bool>())),
        prop::option::of(0u32..8),
    )
        .prop_map(
            |(
                order,
                n_grid,
                grid_values,
                n_zip,
                zip_len,
                mut zip_values,
                zip_firsts,
                sample,
                filter,
            )| {
                for (g, first) in zip_firsts.into_iter().enumerate() {
                    zip_values[2 * g] = first;
                }
                let mut next = order.into_iter();
                let grid: Vec<(usize, Vec<u32>)> = grid_values
                    .into_iter()
                    .take(n_grid)
                    .map(|v| (next.next().unwrap(), v))
                    .collect();
                let zips: Vec<Vec<(usize, Vec<u32>)>> = zip_values
                    .chunks(2)
                    .take(n_zip)
                    .map(|pair| {
                        pair.iter()
                            .map(|v| (next.next().unwrap(), v[..zip_len].to_vec()))
                            .collect()
                    })
                    .collect();
                let sample = sample.map(|(count, lhs)| (next.next().unwrap(), count, lhs));
                let filter = if grid.is_empty() { None } else { filter };
                Shape {
                    grid,
                    zips,
                    sample,
                    filter,
                }
            },
        )
}

fn list(param: usize, ks: &[u32]) -> String {
    let v: Vec<String> = ks
        .iter()
        .map(|k| format!("{:?}", value(param, *k)))
        .collect();
    format!("[{}]", v.join(", "))
}

fn study_text(s: &Shape) -> String {
    let mut t = String::from("[study]\nname = \"prop\"\n");
    if let Some(k) = s.filter {
        let (p, _) = s.grid[0];
        t.push_str(&format!(
            "where = [\"{} <= {:?}\"]\n",
            POOL[p].0,
            value(p, k)
        ));
    }
    t.push_str("[base]\nduration = 0.2\n");
    if !s.grid.is_empty() {
        t.push_str("[grid]\n");
        for (p, ks) in &s.grid {
            t.push_str(&format!("\"{}\" = {}\n", POOL[*p].0, list(*p, ks)));
        }
    }
    for group in &s.zips {
        t.push_str("[[zip]]\n");
        for (p, ks) in group {
            t.push_str(&format!("\"{}\" = {}\n", POOL[*p].0, list(*p, ks)));
        }
    }
    if let Some((p, count, lhs)) = s.sample {
        let (lo, hi) = (value(p, 0), value(p, 4));
        t.push_str(&format!(
            "[sample]\nmethod = \"{}\"\ncount = {count}\n\"{}\" = {{ min = {lo:?}, max = {hi:?} }}\n",
            if lhs { "lhs" } else { "random" },
            POOL[p].0
        ));
    }
    t
}

/// The naive expansion: nested loops, grid axes slowest, then each zip, then
/// the sample index; each case's fixed values and whether the filter keeps it.
fn naive(s: &Shape) -> Vec<(BTreeMap<&'static str, f64>, bool)> {
    let mut cases = vec![BTreeMap::new()];
    let dims: Vec<Vec<Vec<(usize, u32)>>> = s
        .grid
        .iter()
        .map(|(p, ks)| ks.iter().map(|k| vec![(*p, *k)]).collect())
        .chain(s.zips.iter().map(|g| {
            (0..g[0].1.len())
                .map(|i| g.iter().map(|(p, ks)| (*p, ks[i])).collect())
                .collect()
        }))
        .collect();
    for dim in &dims {
        let mut next = Vec::new();
        for case in &cases {
            for choice in dim {
                let mut c: BTreeMap<&'static str, f64> = case.clone();
                for (p, k) in choice {
                    c.insert(POOL[*p].0, value(*p, *k));
                }
                next.push(c);
            }
        }
        cases = next;
    }
    if let Some((_, count, _)) = s.sample {
        cases = cases
            .into_iter()
            .flat_map(|c| std::iter::repeat_n(c, count as usize))
            .collect();
    }
    cases
        .into_iter()
        .map(|c| {
            let keep = match s.filter {
                Some(k) => {
                    let (p, _) = s.grid[0];
                    c[POOL[p].0] <= value(p, k)
                }
                None => true,
            };
            (c, keep)
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 200,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn expansion_matches_a_naive_nested_loop(s in shape()) {
        let text = study_text(&s);
        let expected = naive(&s);
        let kept = expected.iter().filter(|(_, k)| *k).count();
        let study = match parse(Path::new("prop.toml"), &text) {
            Ok(study) => study,
            // The only refusal allowed: a filter that keeps no case.
            Err(e) => {
                prop_assert_eq!(kept, 0, "{}\n{}", e, text);
                return Ok(());
            }
        };
        prop_assert_eq!(study.total(), Some(expected.len() as u64), "{}", text);
        let mut seen = 0;
        for (id, (fixed, keep)) in expected.iter().enumerate() {
            let case = study.case(id as u64).unwrap();
            prop_assert_eq!(case.is_some(), *keep, "case {} of\n{}", id, text);
            let Some(settings) = case else { continue };
            seen += 1;
            for (name, v) in fixed {
                prop_assert_eq!(settings.get(*name), Some(&Value::Float(*v)), "case {} {} of\n{}", id, name, text);
            }
            if let Some((p, _, _)) = s.sample {
                let (lo, hi) = (value(p, 0), value(p, 4));
                match settings.get(POOL[p].0) {
                    Some(Value::Float(x)) => prop_assert!(*x >= lo && *x <= hi, "sampled {} outside [{}, {}]", x, lo, hi),
                    other => prop_assert!(false, "sampled value {:?}", other),
                }
            }
        }
        prop_assert_eq!(seen, kept);
    }

    #[test]
    fn random_bytes_never_panic_the_parser(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = parse(Path::new("random.toml"), &text) {
            prop_assert!(e.at.line >= 1 && e.at.column >= 1);
            prop_assert!(e.at.line <= text.lines().count().max(1) + 1, "{} for {:?}", e, text);
            prop_assert!(!e.message.is_empty());
        }
    }

    #[test]
    fn mutated_shipped_studies_never_panic_the_parser(
        which in 0usize..SHIPPED.len(),
        edits in prop::collection::vec((any::<prop::sample::Index>(), 0u8..4, "[ -~\n]{0,6}"), 1..4),
    ) {
        let mut text = SHIPPED[which].1.to_string();
        for (at, kind, insert) in &edits {
            let boundaries: Vec<usize> = (0..=text.len()).filter(|i| text.is_char_boundary(*i)).collect();
            let i = boundaries[at.index(boundaries.len())];
            match kind {
                // Insert printable text.
                0 => text.insert_str(i, insert),
                // Delete up to 6 bytes.
                1 => {
                    let j = boundaries.iter().copied().filter(|j| *j >= i).take(7).last().unwrap();
                    text.replace_range(i..j, "");
                }
                // Duplicate the line that holds i.
                2 => {
                    let start = text[..i].rfind('\n').map_or(0, |s| s + 1);
                    let end = text[i..].find('\n').map_or(text.len(), |e| i + e);
                    let line = text[start..end].to_string();
                    text.insert_str(end, &format!("\n{line}"));
                }
                // Replace one character by a TOML-significant one.
                _ => {
                    let j = boundaries.iter().copied().find(|j| *j > i).unwrap_or(i);
                    let c = ["=", "[", "]", "\"", ",", "{", "-", "."][insert.len() % 8];
                    text.replace_range(i..j, c);
                }
            }
        }
        match parse(Path::new(SHIPPED[which].0), &text) {
            Err(e) => {
                prop_assert!(e.at.line >= 1 && e.at.column >= 1);
                prop_assert!(e.at.line <= text.lines().count().max(1) + 1, "{} for\n{}", e, text);
                prop_assert!(e.to_string().starts_with(SHIPPED[which].0), "{}", e);
            }
            // A mutant that still parses expands and resolves without panicking.
            Ok(study) => {
                let total = study.total().unwrap();
                for id in [0, total / 2, total - 1] {
                    if let Ok(Some(settings)) = study.case(id) {
                        let _ = study.resolve(&settings);
                    }
                }
            }
        }
    }

    #[test]
    fn any_set_value_is_accepted_or_refused_never_a_panic(
        param in 0usize..armsweep_study::params::PARAMS.len(),
        value in prop_oneof![
            any::<f64>().prop_map(|x| x.to_string()),
            (-1e12f64..1e12).prop_map(|x| format!("{x:e}")),
            prop::collection::vec(-1e3f64..1e3, 0..8).prop_map(|v| v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(",")),
            "[ -~]{0,12}",
            Just("nan".to_string()),
            Just("-inf".to_string()),
            Just("1e308".to_string()),
            Just("0".to_string()),
        ],
        other in prop::option::of((0usize..armsweep_study::params::PARAMS.len(), "[0-9.e-]{1,8}")),
    ) {
        use armsweep_study::params::{parse_assignment, resolve, Settings, PARAMS};
        let mut settings = Settings::new();
        for (p, v) in std::iter::once((param, value)).chain(other) {
            match parse_assignment(&format!("{}={v}", PARAMS[p].name)) {
                Ok((spec, v)) => { settings.insert(spec.name, v); }
                Err(e) => prop_assert!(!e.to_string().is_empty()),
            }
        }
        // Resolution refuses or builds a case; a built case has bounded work.
        if let Ok(r) = resolve(&settings) {
            let c = &r.case;
            let bound = match settings.get("integration.max_steps") {
                Some(armsweep_study::params::Value::Int(m)) => *m as f64,
                _ => 1e7,
            };
            prop_assert!((c.periods * c.steps_per_period) as f64 <= bound + 1.0, "{:?}", settings);
        }
    }
}

/// The shipped study files (the 10-million-case scale study is left out: its
/// validation resolves 2,000 cases per parse).
const SHIPPED: &[(&str, &str)] = &[
    ("table1.toml", include_str!("../studies/paper/table1.toml")),
    ("fig3.toml", include_str!("../studies/paper/fig3.toml")),
    ("fig4.toml", include_str!("../studies/paper/fig4.toml")),
    ("delay.toml", include_str!("../studies/paper/delay.toml")),
    (
        "prediction.toml",
        include_str!("../studies/paper/prediction.toml"),
    ),
    (
        "matching.toml",
        include_str!("../studies/bandwidth/matching.toml"),
    ),
    (
        "quickstart.toml",
        include_str!("../studies/examples/quickstart.toml"),
    ),
];
