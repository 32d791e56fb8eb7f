//! `armsweep gui`'s API over real HTTP on 127.0.0.1: answers equal
//! `armsweep simulate --json`, refusals are 4xx JSON with the CLI's
//! messages, the pool is bounded, and only embedded assets are served.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use armsweep_gui::{Gui, Limits};
use armsweep_study::params::{parse_assignment, resolve, Settings};
use serde_json::Value;

/// Starts a server on a free port in a background thread.
fn server(limits: Limits) -> SocketAddr {
    let gui = Gui::bind(0, limits).expect("binds 127.0.0.1:0");
    let addr = gui.addr();
    assert!(addr.ip().is_loopback(), "binds loopback only: {addr}");
    std::thread::spawn(move || gui.serve_until_interrupted());
    addr
}

/// One HTTP/1.1 request; (status, body).
fn http(addr: SocketAddr, method: &str, path: &str, body: &[u8]) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
    let head = format!(
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    s.write_all(head.as_bytes()).unwrap();
    // A refused oversized body may be cut off: the answer still comes.
    let _ = s.write_all(body);
    let mut raw = Vec::new();
    let _ = s.read_to_end(&mut raw);
    let text = String::from_utf8_lossy(&raw);
    let status = text[9..12].parse().unwrap();
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n").unwrap() + 4;
    (status, raw[split..].to_vec())
}

fn post(addr: SocketAddr, body: &str) -> (u16, Value) {
    let (status, body) = http(addr, "POST", "/api/simulate", body.as_bytes());
    (
        status,
        serde_json::from_slice(&body).expect("a JSON answer"),
    )
}

/// What `armsweep simulate --json --set …` prints for these assignments.
fn cli_json(sets: &[&str]) -> Value {
    let mut settings = Settings::new();
    for s in sets {
        let (spec, v) = parse_assignment(s).unwrap();
        settings.insert(spec.name, v);
    }
    let r = resolve(&settings).unwrap();
    let o = armsweep_core::run_case(&r.case, None);
    armsweep_study::case_json(&r, &o)
}

#[test]
fn answers_equal_simulate_json_and_carry_a_bounded_trace() {
    let addr = server(Limits::default());
    let (status, mut got) = post(
        addr,
        r#"{"set": {"robot": "planar3r", "trajectory.kind": "tip", "trajectory.tip_radius": 0.5, "trajectory.tip_angle": 2.0, "control.period": 0.02, "control.prediction_step": 0.005, "motor.gear_ratio": [30, 30, 20]}}"#,
    );
    assert_eq!(status, 200, "{got}");
    let trace = got.as_object_mut().unwrap().remove("trace").unwrap();
    let want = cli_json(&[
        "robot=planar3r",
        "trajectory.kind=tip",
        "trajectory.tip_radius=0.5",
        "trajectory.tip_angle=2.0",
        "control.period=0.02",
        "control.prediction_step=0.005",
        "motor.gear_ratio=[30, 30, 20]",
    ]);
    assert_eq!(got, want, "the same object as simulate --json");
    let columns = trace["columns"].as_object().unwrap();
    let t = columns["t"].as_array().unwrap();
    assert!(t.len() <= 2_001 && t.len() > 1_000, "{} samples", t.len());
    assert_eq!(
        t.last().unwrap().as_f64().unwrap(),
        1.5,
        "the last sample is kept"
    );
    for c in ["x_tip", "y_tip", "x_tip_d", "y_tip_d", "q_j3", "u_j1"] {
        assert_eq!(columns[c].as_array().unwrap().len(), t.len(), "{c}");
    }
    assert_eq!(trace["links"], serde_json::json!([0.4, 0.3, 0.2]));
}

#[test]
fn bad_requests_get_4xx_with_the_cli_message_and_the_server_stays_up() {
    let addr = server(Limits::default());
    let (s, b) = post(addr, r#"{"set": "#);
    assert_eq!(s, 400);
    assert!(b["error"].as_str().unwrap().contains("not JSON"), "{b}");
    let (s, b) = post(addr, r#"[1, 2]"#);
    assert_eq!(s, 400, "{b}");
    let (s, b) = post(addr, r#"{"set": {"control.perod": 0.01}}"#);
    assert_eq!(s, 400);
    let cli = parse_assignment("control.perod=0.01")
        .unwrap_err()
        .to_string();
    assert_eq!(b["error"], cli.as_str(), "the CLI's own message");
    let (s, b) = post(addr, r#"{"set": {"control.period": "fast"}}"#);
    assert_eq!(s, 400);
    assert_eq!(
        b["error"],
        parse_assignment("control.period=fast")
            .unwrap_err()
            .to_string()
            .as_str()
    );
    let (s, b) = post(
        addr,
        r#"{"set": {"trajectory.kind": "tip", "trajectory.tip_radius": 2}}"#,
    );
    assert_eq!(s, 400);
    assert!(
        b["error"]
            .as_str()
            .unwrap()
            .contains("outside the workspace"),
        "{b}"
    );
    let (s, b) = post(addr, r#"{"set": {"payload_error": {"a": 1}}}"#);
    assert_eq!(s, 400, "{b}");
    let big = format!(r#"{{"set": {{}}, "pad": "{}"}}"#, "x".repeat(200_000));
    let (s, _) = http(addr, "POST", "/api/simulate", big.as_bytes());
    assert_eq!(s, 413);
    let (s, b) = post(addr, r#"{"set": {"duration": 2000}}"#);
    assert_eq!(s, 422);
    assert!(
        b["error"]
            .as_str()
            .unwrap()
            .contains("2000000 integration steps"),
        "{b}"
    );
    // Still up.
    let (s, b) = post(addr, r#"{"set": {}}"#);
    assert_eq!(s, 200);
    assert_eq!(b["status"], "ok");
}

#[test]
fn only_embedded_assets_are_served() {
    let addr = server(Limits::default());
    let (s, page) = http(addr, "GET", "/", b"");
    assert_eq!(s, 200);
    let page = String::from_utf8(page).unwrap();
    assert!(
        page.contains("vendor/uPlot.iife.min.js") && !page.contains("http"),
        "no outside URL in the page"
    );
    for (path, _, bytes) in armsweep_gui::assets::ASSETS {
        let (s, body) = http(addr, "GET", &format!("/{path}"), b"");
        assert_eq!((s, body.len()), (200, bytes.len()), "{path}");
    }
    for path in [
        "/../Cargo.toml",
        "/%2e%2e/Cargo.toml",
        "/vendor/../../Cargo.toml",
        "/vendor/..%2f..%2fCargo.toml",
        "/etc/passwd",
        "/engine/gui/assets/app.js",
        "/api/simulate",
    ] {
        let (s, body) = http(addr, "GET", path, b"");
        assert!(s == 404 || s == 405 || s == 400, "{path}: {s}");
        assert!(
            !String::from_utf8_lossy(&body).contains("[workspace]"),
            "{path}"
        );
    }
}

#[test]
fn the_pool_is_bounded() {
    // One worker, one waiting request: a third concurrent one is refused.
    let addr = server(Limits {
        workers: 1,
        max_waiting: 1,
        ..Limits::default()
    });
    // About 0.4 s each in a release build.
    let slow = r#"{"set": {"robot": "planar3r", "duration": 990}}"#;
    let handles: Vec<_> = (0..3)
        .map(|i| {
            std::thread::sleep(Duration::from_millis(if i == 0 { 0 } else { 40 }));
            std::thread::spawn(move || post(addr, slow).0)
        })
        .collect();
    let mut codes: Vec<u16> = handles.into_iter().map(|h| h.join().unwrap()).collect();
    codes.sort();
    assert_eq!(
        codes,
        vec![200, 200, 503],
        "two run (one waits), one is refused"
    );
}
