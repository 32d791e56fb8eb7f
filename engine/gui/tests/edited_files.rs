//! The server outlives edits of the files a request names (issue 33): a
//! catalogue edited between two requests is read again, so the page shows
//! what `armsweep simulate` prints for the same settings now.

use armsweep_gui::api::simulate_body;
use armsweep_gui::Limits;

#[test]
fn a_catalogue_edited_between_requests_is_read_again() {
    let d = std::env::temp_dir().join(format!("armsweep-gui-edited-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let d = std::fs::canonicalize(d).unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let original = std::fs::read_to_string(root.join("motors/illustrative.csv")).unwrap();
    let catalogue = d.join("m.csv");
    std::fs::write(&catalogue, &original).unwrap();
    let limits = Limits {
        root: d.clone(),
        ..Limits::default()
    };
    let body = br#"{"set": {"motor.catalog": "m.csv", "motor.model": "M-60", "duration": 0.5}}"#;
    let msqerr1 = |limits: &Limits| {
        let answer = simulate_body(body, limits).unwrap_or_else(|_| panic!("an answer"));
        answer["msqerr1"].as_f64().expect("an ok case")
    };
    let before = msqerr1(&limits);
    assert_eq!(
        msqerr1(&limits).to_bits(),
        before.to_bits(),
        "the same file, the same answer"
    );
    let edited = original.replacen("M-60,3.0", "M-60,0.5", 1);
    assert_ne!(edited, original);
    std::fs::write(&catalogue, edited).unwrap();
    let after = msqerr1(&limits);
    assert_ne!(after, before, "the edited resistance is simulated");
    std::fs::write(&catalogue, &original).unwrap();
    assert_eq!(
        msqerr1(&limits).to_bits(),
        before.to_bits(),
        "and the restored one"
    );
}
