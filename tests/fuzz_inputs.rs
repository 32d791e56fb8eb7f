//! Fuzzing the readers of the files a study names (issue 33): URDF text of
//! random structure, numbers, nesting and damage, and catalogue CSV of
//! random headers, cells and sizes. Whatever the text, the reader answers
//! with a value that holds its invariants or with an error that names the
//! file (and a line within it, when it gives one): never a panic, a stack
//! overflow or a hang. The special files (FIFO, devices, folders, files
//! above the size limits) are tests/hardening_inputs.rs.

use armsweep_study::robots::{catalog, urdf};
use armsweep_study::{CatalogColumn, Results};
use proptest::prelude::*;

/// Lines a located error may point at: 1 to one past the last newline.
fn line_count(text: &str) -> usize {
    text.matches('\n').count() + 1
}

/// A number as a file may write it: plain, extreme, or not one at all.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (-3.0f64..3.0).prop_map(|x| format!("{x:.4}")),
        2 => (1e-4f64..10.0).prop_map(|x| format!("{x:e}")),
        1 => any::<f64>().prop_map(|x| format!("{x:e}")),
        1 => prop::sample::select(vec![
            "0", "-0", "1e308", "1e309", "-1e309", "NaN", "nan", "inf", "-inf", "", " ", "x",
            "1,5", "0x10", "1e", "+1", ".5", "5.", "١",
        ])
        .prop_map(str::to_string),
    ]
}

/// Three numbers (sometimes two or four) for `xyz`, `rpy`.
fn triple() -> impl Strategy<Value = String> {
    prop::collection::vec(number(), 2..=4).prop_map(|v| v.join(" "))
}

/// A link or joint name, often one that another element uses.
fn name() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (0u8..6).prop_map(|i| format!("l{i}")),
        1 => prop::sample::select(vec!["", "base", "a&amp;b", "é", "l0 ", "x\u{202e}y"])
            .prop_map(str::to_string),
    ]
}

/// One `<link>` with an optional `<inertial>`.
fn link() -> impl Strategy<Value = String> {
    (
        name(),
        proptest::option::of((number(), prop::collection::vec(number(), 6), triple(), triple())),
    )
        .prop_map(|(n, inertial)| match inertial {
            None => format!("<link name=\"{n}\"/>"),
            Some((m, i, xyz, rpy)) => format!(
                "<link name=\"{n}\"><inertial><origin xyz=\"{xyz}\" rpy=\"{rpy}\"/><mass value=\"{m}\"/><inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/></inertial></link>",
                i[0], i[1], i[2], i[3], i[4], i[5]
            ),
        })
}

/// One `<joint>` between two named links, of any (or no) type.
fn joint() -> impl Strategy<Value = String> {
    let kind = prop::sample::select(vec![
        "revolute",
        "revolute",
        "continuous",
        "fixed",
        "prismatic",
        "floating",
        "hinge",
        "",
    ]);
    (
        (0u8..8),
        kind,
        name(),
        name(),
        triple(),
        triple(),
        proptest::option::of(prop::collection::vec(number(), 4)),
    )
        .prop_map(|(i, kind, parent, child, xyz, axis, limit)| {
            let limit = limit.map_or(String::new(), |l| {
                format!(
                    "<limit lower=\"{}\" upper=\"{}\" effort=\"{}\" velocity=\"{}\"/>",
                    l[0], l[1], l[2], l[3]
                )
            });
            format!(
                "<joint name=\"j{i}\" type=\"{kind}\"><parent link=\"{parent}\"/><child link=\"{child}\"/><origin xyz=\"{xyz}\"/><axis xyz=\"{axis}\"/>{limit}</joint>"
            )
        })
}

/// Damage done to a well-formed file: text cut off, a fragment of markup
/// let in, or the whole wrapped in elements nested `n` deep.
#[derive(Clone, Debug)]
enum Damage {
    None,
    Cut(usize),
    Insert(usize, &'static str),
    Nest(usize),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        4 => Just(Damage::None),
        1 => any::<usize>().prop_map(Damage::Cut),
        2 => (
            any::<usize>(),
            prop::sample::select(vec![
                "<", ">", "</robot>", "<robot name=\"x\">", "<!--", "-->", "<![CDATA[", "]]>",
                "&bogus;", "&#0;", "\"", "<joint ", "<xacro:include/>", "<?xml version=\"1.0\"?>",
                "<!DOCTYPE r [<!ENTITY e \"x\">]>", "\u{feff}", "\0", "\r\n",
            ])
        )
            .prop_map(|(at, s)| Damage::Insert(at, s)),
        1 => (0usize..300).prop_map(Damage::Nest),
    ]
}

/// The byte index at or before `at` (modulo the length) that starts a char.
fn boundary(text: &str, at: usize) -> usize {
    let mut i = at % (text.len() + 1);
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// A serial chain of `n` revolute (or fixed, or continuous) joints whose
/// links have physical inertias of random size: a file that often reads.
fn chain() -> impl Strategy<Value = Vec<String>> {
    let xyz = prop_oneof![
        4 => prop::array::uniform3(-1.0f64..1.0).prop_map(|[x, y, z]| format!("{x} {y} {z}")),
        1 => triple(),
    ];
    let body = (
        1e-3f64..50.0,
        1e-4f64..5.0,
        xyz,
        (-1.0f64..1.0, -1.0f64..1.0, 0.1f64..1.0),
    );
    let kind = prop::sample::select(vec!["revolute", "revolute", "continuous", "fixed"]);
    prop::collection::vec((body, kind), 1..15).prop_map(|links| {
        let mut out = vec!["<link name=\"l0\"/>".to_string()];
        for (i, ((m, inertia, xyz, (ax, ay, az)), kind)) in links.into_iter().enumerate() {
            out.push(format!(
                "<link name=\"l{}\"><inertial><origin xyz=\"0 0 0.1\"/><mass value=\"{m}\"/><inertia ixx=\"{inertia}\" ixy=\"0\" ixz=\"0\" iyy=\"{inertia}\" iyz=\"0\" izz=\"{inertia}\"/></inertial></link>",
                i + 1
            ));
            out.push(format!(
                "<joint name=\"j{i}\" type=\"{kind}\"><parent link=\"l{i}\"/><child link=\"l{}\"/><origin xyz=\"{xyz}\"/><axis xyz=\"{ax} {ay} {az}\"/><limit lower=\"-1\" upper=\"1\" effort=\"10\" velocity=\"2\"/></joint>",
                i + 1
            ));
        }
        out
    })
}

fn urdf_text() -> impl Strategy<Value = String> {
    let parts = (
        prop::collection::vec(link(), 0..8),
        prop::collection::vec(joint(), 0..8),
        proptest::bool::ANY,
    )
        .prop_map(|(links, joints, interleave)| {
            let mut body: Vec<String> = links;
            if interleave {
                for (k, j) in joints.into_iter().enumerate() {
                    body.insert((2 * k + 1).min(body.len()), j);
                }
            } else {
                body.extend(joints);
            }
            body
        });
    (prop_oneof![parts, chain()], damage()).prop_map(|(body, damage)| {
        let text = format!("<robot name=\"r\">\n{}\n</robot>\n", body.join("\n"));
        match damage {
            Damage::None => text,
            Damage::Cut(at) => text[..boundary(&text, at)].to_string(),
            Damage::Insert(at, s) => {
                let at = boundary(&text, at);
                format!("{}{s}{}", &text[..at], &text[at..])
            }
            Damage::Nest(n) => format!("{}{text}{}", "<a>".repeat(n), "</a>".repeat(n)),
        }
    })
}

/// A URDF reading: the arm's invariants, or an error located in the file.
fn check_urdf(text: &str, tip: Option<&str>) -> Result<(), TestCaseError> {
    match urdf::parse(text, "f.urdf", tip) {
        Ok(arm) => {
            let n = arm.chain.dof();
            prop_assert!((1..=armsweep_core::dynamics::MAX_DOF).contains(&n));
            prop_assert_eq!(arm.joint_names.len(), n);
            prop_assert_eq!(arm.limits.len(), n);
            let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
            for f in arm.chain.joints() {
                prop_assert!(finite(&f.origin) && f.rotation.iter().all(|r| finite(r)));
            }
            prop_assert!(finite(&arm.chain.tool()));
            for b in arm.chain.bodies() {
                prop_assert!(b.mass.is_finite() && b.mass > 0.0, "{:?}", b);
                prop_assert!(b.inertia.iter().flatten().all(|v| v.is_finite()));
            }
        }
        Err(e) => {
            prop_assert_eq!(&e.file, "f.urdf");
            prop_assert!(!e.message.is_empty());
            if let Some(line) = e.line {
                prop_assert!(
                    (1..=line_count(text)).contains(&line),
                    "line {} of {}: {}",
                    line,
                    line_count(text),
                    e
                );
            }
        }
    }
    Ok(())
}

/// A header field: a known column (any case, with or without a unit), an
/// extra one, or one that normalises like another.
fn header_field() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => prop::sample::select(vec![
            "name", "ra", "la", "ki", "kb", "jm", "bm", "i_cont", "i_peak", "RA", "ra [ohm]",
            "jm [kg m^2]", "ki [mNm/A]", "kn [rpm/V]", "k", "jm [g cm^2]", "ra [mH]",
            "kb [V s]", "la [uH",
        ])
        .prop_map(str::to_string),
        3 => prop::sample::select(vec![
            "price", "price [EUR]", "a b", "a-b", "A_B", "part number", "Part-Number", "",
            "#", "gear ratio", "model", "\"q, r\"", "名前", "ra.", "x\u{202e}", "mass [kg",
        ])
        .prop_map(str::to_string),
    ]
}

/// A cell: a number, a name (often repeated), quoted text or damage.
fn cell() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => number(),
        2 => (0u8..5).prop_map(|i| format!("M{i}")),
        1 => prop::sample::select(vec![
            "\"a, b\"", "\"unclosed", "\"\"", "\"x\"\"y\"", "a\tb", "x\u{202e}y", "é", "#",
            " M1 ", "=cmd|' /C calc'!A0",
        ])
        .prop_map(str::to_string),
        1 => (0usize..1100).prop_map(|n| "x".repeat(n)),
    ]
}

/// A header of the required columns in any order with some others, and
/// rows of as many cells: positive numbers, distinct names, now and then
/// a random cell.
fn good_catalogue() -> impl Strategy<Value = (Vec<String>, Vec<Vec<String>>)> {
    let columns = (
        Just(vec!["name", "ra", "ki", "kb", "jm"]),
        prop::sample::subsequence(
            vec![
                "la",
                "bm",
                "i_cont",
                "i_peak",
                "price [EUR]",
                "mass",
                "part number",
            ],
            0..=7,
        ),
    )
        .prop_map(|(mut need, more)| {
            need.extend(more);
            need
        })
        .prop_shuffle();
    (columns, 1usize..20).prop_flat_map(|(columns, n)| {
        let width = columns.len();
        let value = prop_oneof![
            12 => (1e-4f64..10.0).prop_map(|x| format!("{x}")),
            1 => cell(),
        ];
        let rows = prop::collection::vec(prop::collection::vec(value, width), n);
        (Just(columns), rows).prop_map(|(columns, mut rows)| {
            let at = columns.iter().position(|c| *c == "name").unwrap();
            for (k, row) in rows.iter_mut().enumerate() {
                row[at] = format!("M{k}");
            }
            (columns.into_iter().map(str::to_string).collect(), rows)
        })
    })
}

fn catalogue_text() -> impl Strategy<Value = String> {
    let random = (
        prop::collection::vec(header_field(), 0..12),
        prop::collection::vec(prop::collection::vec(cell(), 0..12), 0..12),
    );
    (
        prop_oneof![random, good_catalogue()],
        proptest::bool::weighted(0.2),
        proptest::bool::weighted(0.2),
        proptest::bool::weighted(0.2),
    )
        .prop_map(|((header, rows), bom, crlf, comments)| {
            let eol = if crlf { "\r\n" } else { "\n" };
            let mut text = String::new();
            if bom {
                text.push('\u{feff}');
            }
            if comments {
                text.push_str(&format!("# a comment{eol}{eol}"));
            }
            text.push_str(&header.join(","));
            text.push_str(eol);
            for (k, row) in rows.iter().enumerate() {
                if comments && k % 3 == 1 {
                    text.push_str(&format!("  # row{eol}"));
                }
                text.push_str(&row.join(","));
                text.push_str(eol);
            }
            text
        })
}

/// A catalogue reading: its invariants (and a results layout without a
/// repeated name), or an error located in the file.
fn check_catalogue(text: &str) -> Result<(), TestCaseError> {
    match catalog::parse(text, "m.csv") {
        Ok(cat) => {
            prop_assert!(!cat.motors.is_empty());
            prop_assert!(cat.motors.len() <= catalog::MAX_MOTORS);
            for (i, m) in cat.motors.iter().enumerate() {
                for v in [m.ra, m.ki, m.kb, m.jm] {
                    prop_assert!(v.is_finite() && v > 0.0, "{:?}", m);
                }
                for v in [m.la, m.bm] {
                    prop_assert!(v.is_finite() && v >= 0.0, "{:?}", m);
                }
                prop_assert_eq!(cat.position(&m.name), Some(i));
                prop_assert_eq!(m.extra.len(), cat.extra_columns.len());
                prop_assert!((1..=line_count(text)).contains(&m.line));
            }
            let columns = CatalogColumn::of([&cat]);
            prop_assert_eq!(columns.len(), cat.extra_columns.len());
            let layout = Results::with_catalog_columns(3, columns);
            let mut names: Vec<&str> = layout
                .schema()
                .fields()
                .iter()
                .map(|f| f.name().as_str())
                .collect();
            let all = names.len();
            names.sort_unstable();
            names.dedup();
            prop_assert_eq!(names.len(), all, "a results column named twice");
        }
        Err(e) => {
            prop_assert_eq!(&e.file, "m.csv");
            prop_assert!(!e.message.is_empty());
            if let Some(line) = e.line {
                prop_assert!((1..=line_count(text)).contains(&line), "{}", e);
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 512,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn any_urdf_text_reads_as_an_arm_or_a_located_error(
        text in urdf_text(),
        tip in proptest::option::weighted(0.2, name()),
    ) {
        check_urdf(&text, tip.as_deref())?;
    }

    #[test]
    fn any_catalogue_text_reads_as_motors_or_a_located_error(text in catalogue_text()) {
        check_catalogue(&text)?;
    }

    /// Arbitrary bytes through the file loaders (UTF-8 checked there).
    #[test]
    fn any_bytes_load_as_a_value_or_a_located_error(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let dir = std::env::temp_dir().join(format!("armsweep-fuzz-inputs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (u, c) = (dir.join("f.urdf"), dir.join("m.csv"));
        std::fs::write(&u, &bytes).unwrap();
        std::fs::write(&c, &bytes).unwrap();
        if let Err(e) = urdf::load(&u, None) {
            prop_assert_eq!(&e.file, &u.display().to_string());
        }
        if let Err(e) = catalog::load(&c) {
            prop_assert_eq!(&e.file, &c.display().to_string());
        }
        if let Ok(text) = std::str::from_utf8(&bytes) {
            check_urdf(text, None)?;
            check_catalogue(text)?;
        }
    }
}

/// The generators reach both answers: some arms read, some catalogues
/// read (a fuzzer that only ever makes errors tests half the reader).
#[test]
fn the_generators_make_valid_files_too() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let (mut arms, mut catalogues) = (0, 0);
    for _ in 0..3000 {
        let text = urdf_text().new_tree(&mut runner).unwrap().current();
        arms += usize::from(urdf::parse(&text, "f.urdf", None).is_ok());
        let text = catalogue_text().new_tree(&mut runner).unwrap().current();
        catalogues += usize::from(catalog::parse(&text, "m.csv").is_ok());
    }
    assert!(
        arms > 100 && catalogues > 100,
        "{arms} arms, {catalogues} catalogues"
    );
}
