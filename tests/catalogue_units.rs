//! Units in catalogue headers (issue 35): a datasheet-unit catalogue runs
//! as its SI twin, and a header whose unit is unknown or does not fit its
//! column is refused at the header's line, with nothing run.

mod common;
use common::{armsweep, fresh_dir, stderr, stdout};

use armsweep_study::robots::catalog;
use serde_json::Value as Json;

fn close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-12 * b.abs().max(a.abs())
}

/// `simulate --json` of `motor.model=MODEL` from `catalogue`.
fn simulate(catalogue: &str, model: &str) -> Json {
    let o = armsweep(&[
        "simulate",
        "--json",
        "--set",
        "duration=0.3",
        "--set",
        &format!("motor.catalog={catalogue}"),
        "--set",
        &format!("motor.model={model}"),
    ]);
    assert!(o.status.success(), "{catalogue} {model}: {}", stderr(&o));
    serde_json::from_str(&stdout(&o)).unwrap()
}

#[test]
fn the_datasheet_catalogue_is_its_si_twin() {
    let si = catalog::load("motors/illustrative.csv".as_ref()).unwrap();
    let ds = catalog::load("motors/datasheet.csv".as_ref()).unwrap();
    assert_eq!(si.motors.len(), ds.motors.len());
    assert_eq!(ds.extra_columns, si.extra_columns);
    assert_eq!(ds.extra_units, si.extra_units);
    // The datasheet's units are not SI: the file would be wrong if read as SI.
    assert!(ds.column_units.iter().any(|u| u.text == "mNm/A"));
    assert!(ds.column_units.iter().any(|u| u.column == "kn"));
    for (a, b) in si.motors.iter().zip(&ds.motors) {
        assert_eq!(a.name, b.name);
        for (what, x, y) in [
            ("ra", a.ra, b.ra),
            ("la", a.la, b.la),
            ("ki", a.ki, b.ki),
            ("kb", a.kb, b.kb),
            ("jm", a.jm, b.jm),
            ("bm", a.bm, b.bm),
        ] {
            assert!(close(x, y), "{} {what}: SI {x}, datasheet {y}", a.name);
        }
        // Decimal prefixes convert exactly; only kb = 1/kn may round.
        assert_eq!(
            (a.ra, a.la, a.ki, a.jm, a.bm),
            (b.ra, b.la, b.ki, b.jm, b.bm),
            "{}",
            a.name
        );
        assert_eq!((a.i_cont, a.i_peak), (b.i_cont, b.i_peak));
        assert_eq!(a.extra, b.extra);

        let (x, y) = (
            simulate("motors/illustrative.csv", &a.name),
            simulate("motors/datasheet.csv", &a.name),
        );
        assert_eq!(x["status"], "ok");
        for key in [
            "motor.ra", "motor.la", "motor.ki", "motor.kb", "motor.jm", "motor.bm",
        ] {
            let (p, q) = (&x["parameters"][key], &y["parameters"][key]);
            for j in 0..2 {
                let (p, q) = (p[j].as_f64().unwrap(), q[j].as_f64().unwrap());
                assert!(close(p, q), "{} {key}: {p} vs {q}", a.name);
            }
        }
        let (p, q) = (
            x["msqerr1"].as_f64().unwrap(),
            y["msqerr1"].as_f64().unwrap(),
        );
        assert!(p > 0.0 && close(p, q), "{} msqerr1: {p} vs {q}", a.name);
    }
}

#[test]
fn a_header_unit_sets_the_motor_in_si() {
    let dir = fresh_dir("catalogue-units", "convert");
    let csv = dir.join("m.csv");
    std::fs::write(
        &csv,
        "name,ra [mOhm],la [uH],ki [mNm/A],kb [V/krpm],jm [kg cm^2],bm [N m s/rad],i_cont [mA]\n\
         A,299,82,60.3,6.3,0.3,1e-6,5770\n",
    )
    .unwrap();
    let j = simulate(csv.to_str().unwrap(), "A");
    let p = &j["parameters"];
    let kb = 6.3e-3 * 60.0 / (2.0 * std::f64::consts::PI);
    for (key, want) in [
        ("motor.ra", 0.299),
        ("motor.la", 8.2e-5),
        ("motor.ki", 0.0603),
        ("motor.kb", kb),
        ("motor.jm", 3e-5),
        ("motor.bm", 1e-6),
        ("motor.i_cont", 5.77),
    ] {
        let got = p[key][0].as_f64().unwrap();
        assert!(close(got, want), "{key}: {got}, want {want}");
    }
}

#[test]
fn a_unit_that_does_not_fit_is_refused_at_the_header_line_with_nothing_run() {
    let dir = fresh_dir("catalogue-units", "refuse");
    let csv = dir.join("m.csv");
    let file = csv.to_str().unwrap();
    for (header, needle) in [
        ("ki [mH],kb", "`mH` is an inductance (H), but `ki` takes a torque constant (N m/A), e.g. `ki [mNm/A]`"),
        ("ki [furlong],kb", "`furlong` is not a unit"),
        ("ki,kb [V s]", "differ by the radian"),
        ("ki,kb,kn [rpm/V]", "both `kb` and `kn`"),
        ("ki", "no `kb` column"),
        ("k,ki", "`k` alone"),
        // A motor constant that would travel as an extra column instead.
        ("ki,kb,la (mH)", "header `la (mH)` is the motor column `la` with its unit in parentheses: write `la [mH]`"),
        ("ki,kb,b_m", "header `b_m` reads as the motor column `bm`: write `bm`"),
        ("ki,kb,I-Cont", "header `I-Cont` reads as the motor column `i_cont`"),
    ] {
        let cells = header.split(',').count() + 3;
        std::fs::write(
            &csv,
            format!("# made up\nname,ra,jm,{header}\nA{}\n", ",1".repeat(cells - 1)),
        )
        .unwrap();
        let o = armsweep(&[
            "simulate",
            "--set",
            &format!("motor.catalog={file}"),
            "--set",
            "motor.model=A",
        ]);
        assert_eq!(o.status.code(), Some(2), "{header}");
        let e = stderr(&o);
        assert!(e.contains(&format!("{file}:2:")) && e.contains(needle), "{header}: {e}");
        assert!(stdout(&o).is_empty(), "{header}: nothing run");
    }
}
