//! `armsweep gui`'s API over real HTTP on 127.0.0.1: answers equal
//! `armsweep simulate --json`, refusals are 4xx JSON with the CLI's
//! messages, the pool is bounded, and only embedded assets are served.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use armsweep_gui::{Gui, Limits};
use armsweep_study::params::{parse_assignment, resolve, Settings};
use serde_json::Value;

/// The repository's folder.
fn repo() -> PathBuf {
    std::fs::canonicalize(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).unwrap()
}

/// Starts a server on a free port in a background thread.
fn server(limits: Limits) -> SocketAddr {
    server_with_stop(limits).0
}

/// A server, its stop flag and the thread serving it.
fn server_with_stop(
    limits: Limits,
) -> (
    SocketAddr,
    Arc<AtomicBool>,
    std::thread::JoinHandle<Result<(), armsweep_gui::GuiError>>,
) {
    let gui = Gui::bind(0, limits).expect("binds 127.0.0.1:0");
    let addr = gui.addr();
    assert!(addr.ip().is_loopback(), "binds loopback only: {addr}");
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let handle = std::thread::spawn(move || gui.serve_until(flag));
    (addr, stop, handle)
}

/// One HTTP/1.1 request; (status, body).
fn http(addr: SocketAddr, method: &str, path: &str, body: &[u8]) -> (u16, Vec<u8>) {
    let head = format!(
        "Host: 127.0.0.1:{}\r\nContent-Type: application/json\r\n",
        addr.port()
    );
    http_with(addr, method, path, &head, body)
}

/// One HTTP/1.1 request with these header lines (each ending in CRLF).
fn http_with(
    addr: SocketAddr,
    method: &str,
    path: &str,
    headers: &str,
    body: &[u8],
) -> (u16, Vec<u8>) {
    let (status, _, body) = http_full(addr, method, path, headers, body);
    (status, body)
}

/// [`http_with`], also returning the response's header lines (lower-cased
/// names, `name: value` each).
fn http_full(
    addr: SocketAddr,
    method: &str,
    path: &str,
    headers: &str,
    body: &[u8],
) -> (u16, Vec<String>, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
    let head = format!(
        "{method} {path} HTTP/1.1\r\n{headers}Content-Length: {}\r\nConnection: close\r\n\r\n",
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
    let head = String::from_utf8_lossy(&raw[..split]);
    let lines = head
        .lines()
        .skip(1)
        .filter(|l| !l.is_empty())
        .map(|l| match l.split_once(':') {
            Some((n, v)) => format!("{}: {}", n.to_ascii_lowercase(), v.trim()),
            None => l.to_string(),
        })
        .collect();
    (status, lines, raw[split..].to_vec())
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

/// The API takes a URDF arm as `simulate --set robot=FILE.urdf` does, and
/// answers with its joints named.
#[test]
fn a_urdf_arm_is_simulated_as_the_cli_does() {
    let addr = server(Limits {
        root: repo(),
        ..Limits::default()
    });
    let ur5 = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/ur5/ur5.urdf");
    let body = serde_json::json!({ "set": { "robot": ur5, "duration": 0.5 } }).to_string();
    let (status, mut got) = post(addr, &body);
    assert_eq!(status, 200, "{got}");
    got.as_object_mut().unwrap().remove("trace");
    let robot = format!("robot={ur5}");
    assert_eq!(got, cli_json(&[robot.as_str(), "duration=0.5"]));
    assert_eq!(got["joints"][0], "shoulder_pan_joint");
    assert_eq!(got["status"], "ok");
    let missing = r#"{"set": {"robot": "nowhere.urdf"}}"#;
    let (status, got) = post(addr, missing);
    assert_eq!(status, 400, "{got}");
    assert!(
        got["error"]
            .as_str()
            .unwrap()
            .contains("cannot read the URDF file"),
        "{got}"
    );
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
        b["error"].as_str().unwrap().contains("2440000 steps"),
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
    let slow = r#"{"set": {"robot": "planar3r", "duration": 800}}"#;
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

#[test]
fn other_pages_cannot_drive_it() {
    let addr = server(Limits::default());
    let port = addr.port();
    let body = br#"{"set": {}}"#;
    let host = format!("Host: 127.0.0.1:{port}\r\n");
    // Simple cross-origin requests (no preflight) carry these types.
    for ct in [
        "text/plain",
        "application/x-www-form-urlencoded",
        "multipart/form-data; boundary=x",
        "",
    ] {
        let headers = if ct.is_empty() {
            host.clone()
        } else {
            format!("{host}Content-Type: {ct}\r\n")
        };
        let (s, b) = http_with(addr, "POST", "/api/simulate", &headers, body);
        assert_eq!(s, 415, "{ct}: {}", String::from_utf8_lossy(&b));
    }
    let (s, _) = http_with(
        addr,
        "POST",
        "/api/simulate",
        &format!("{host}Content-Type: application/json; charset=utf-8\r\n"),
        body,
    );
    assert_eq!(s, 200, "JSON with a charset is JSON");
    // DNS rebinding: the page's own host name, or another port.
    for h in [
        "evil.example".to_string(),
        format!("evil.example:{port}"),
        format!("127.0.0.1:{}", port.wrapping_add(1)),
        "127.0.0.1".to_string(),
    ] {
        let headers = format!("Host: {h}\r\nContent-Type: application/json\r\n");
        let (s, b) = http_with(addr, "POST", "/api/simulate", &headers, body);
        assert_eq!(s, 403, "{h}: {}", String::from_utf8_lossy(&b));
        let (s, _) = http_with(addr, "GET", "/", &format!("Host: {h}\r\n"), b"");
        assert_eq!(s, 403, "the page too, under {h}");
    }
    for h in [format!("localhost:{port}"), format!("[::1]:{port}")] {
        let headers = format!("Host: {h}\r\nContent-Type: application/json\r\n");
        assert_eq!(
            http_with(addr, "POST", "/api/simulate", &headers, body).0,
            200,
            "{h}"
        );
    }
}

#[test]
fn repeated_keys_are_refused() {
    let addr = server(Limits::default());
    for body in [
        r#"{"set": {"control.period": 0.05, "control.period": 0.025}}"#,
        r#"{"set": {"payload_error": 0.1}, "set": {"payload_error": 0.2}}"#,
    ] {
        let (s, b) = post(addr, body);
        assert_eq!(s, 400, "{body}: {b}");
        assert!(
            b["error"].as_str().unwrap().contains("more than once"),
            "{b}"
        );
    }
}

#[test]
fn work_beyond_the_bound_is_422_before_any_work() {
    let addr = server(Limits::default());
    let t0 = Instant::now();
    let (s, b) = post(addr, r#"{"set": {"control.prediction_step": 1e-12}}"#);
    assert_eq!(s, 422, "{b}");
    let e = b["error"].as_str().unwrap();
    assert!(
        e.contains("control.prediction_step") && e.contains("prediction RK4 steps"),
        "{e}"
    );
    assert!(
        t0.elapsed() < Duration::from_secs(5),
        "refused before any work"
    );
}

/// Opens a connection, sends half a request and keeps it open.
fn half_sent(addr: SocketAddr, headers_done: bool) -> TcpStream {
    let mut s = TcpStream::connect(addr).unwrap();
    let text = if headers_done {
        format!("POST /api/simulate HTTP/1.1\r\nHost: 127.0.0.1:{}\r\nContent-Type: application/json\r\nContent-Length: 100\r\n\r\n{{\"set\"", addr.port())
    } else {
        "POST /api/simulate HTTP/1.1\r\nHost: 127.0".to_string()
    };
    s.write_all(text.as_bytes()).unwrap();
    s
}

#[test]
fn clients_that_leave_while_waiting_give_their_place_back() {
    let addr = server(Limits {
        workers: 1,
        max_waiting: 2,
        ..Limits::default()
    });
    // About 0.4 s of work holds the one worker.
    let slow = r#"{"set": {"robot": "planar3r", "duration": 800}}"#;
    let busy = std::thread::spawn(move || post(addr, slow).0);
    std::thread::sleep(Duration::from_millis(50));
    // Two clients queue behind it and disconnect before their turn.
    for _ in 0..2 {
        let mut s = TcpStream::connect(addr).unwrap();
        let head = format!(
            "POST /api/simulate HTTP/1.1\r\nHost: 127.0.0.1:{}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{slow}",
            addr.port(),
            slow.len()
        );
        s.write_all(head.as_bytes()).unwrap();
        std::thread::sleep(Duration::from_millis(30));
        drop(s);
    }
    assert_eq!(busy.join().unwrap(), 200);
    std::thread::sleep(Duration::from_millis(300));
    // Their places are free again: requests are served, not 503.
    for _ in 0..3 {
        let (s, b) = post(addr, r#"{"set": {}}"#);
        assert_eq!(s, 200, "{b}");
    }
}

#[test]
fn slow_headers_and_bodies_time_out() {
    let addr = server(Limits {
        header_timeout: Duration::from_millis(500),
        body_timeout: Duration::from_millis(500),
        ..Limits::default()
    });
    for headers_done in [false, true] {
        let mut s = half_sent(addr, headers_done);
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        let t0 = Instant::now();
        let mut answer = Vec::new();
        let _ = s.read_to_end(&mut answer);
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "dropped after the timeout ({headers_done})"
        );
        if headers_done {
            assert!(
                String::from_utf8_lossy(&answer).starts_with("HTTP/1.1 408"),
                "{}",
                String::from_utf8_lossy(&answer)
            );
        }
    }
    assert_eq!(post(addr, r#"{"set": {}}"#).0, 200);
}

#[test]
fn shutdown_completes_while_workers_are_busy_and_a_request_is_half_sent() {
    let (addr, stop, handle) = server_with_stop(Limits {
        workers: 2,
        max_steps: 50_000_000,
        ..Limits::default()
    });
    // Two long simulations (several seconds each) and a half-sent request.
    let long = r#"{"set": {"robot": "planar3r", "duration": 9000}}"#;
    let _busy: Vec<_> = (0..2)
        .map(|_| std::thread::spawn(move || http(addr, "POST", "/api/simulate", long.as_bytes()).0))
        .collect();
    let _half = half_sent(addr, true);
    let _half_head = half_sent(addr, false);
    std::thread::sleep(Duration::from_millis(200));
    let t0 = Instant::now();
    stop.store(true, Ordering::SeqCst);
    handle.join().unwrap().unwrap();
    assert!(
        t0.elapsed() < Duration::from_secs(4),
        "stopped in {:?}",
        t0.elapsed()
    );
    assert!(TcpStream::connect(addr).is_err(), "no longer listening");
}

/// Every answer, page, API result or refusal, forbids framing and pins the
/// page to its own files (issue 33).
#[test]
fn every_response_carries_the_security_headers() {
    let addr = server(Limits {
        max_body: 1024,
        ..Limits::default()
    });
    let port = addr.port();
    let host = format!("Host: 127.0.0.1:{port}\r\n");
    let json = format!("{host}Content-Type: application/json\r\n");
    let big = vec![b' '; 4096];
    let cases: Vec<(&str, &str, String, &[u8], u16)> = vec![
        ("GET", "/", host.clone(), b"", 200),
        ("GET", "/app.js", host.clone(), b"", 200),
        ("GET", "/vendor/uPlot.min.css", host.clone(), b"", 200),
        ("GET", "/nowhere", host.clone(), b"", 404),
        ("GET", "/api/simulate", host.clone(), b"", 405),
        (
            "POST",
            "/api/simulate",
            json.clone(),
            br#"{"set": {}}"#,
            200,
        ),
        (
            "POST",
            "/api/simulate",
            json.clone(),
            br#"{"set": {"x": 1}}"#,
            400,
        ),
        ("POST", "/api/simulate", json.clone(), &big, 413),
        (
            "POST",
            "/api/simulate",
            host.clone(),
            br#"{"set": {}}"#,
            415,
        ),
        ("GET", "/", "Host: evil.example\r\n".into(), b"", 403),
    ];
    for (method, path, headers, body, want) in cases {
        let (status, head, _) = http_full(addr, method, path, &headers, body);
        assert_eq!(status, want, "{method} {path}");
        let has = |line: &str| head.iter().any(|h| h == line);
        let csp = head
            .iter()
            .find_map(|h| h.strip_prefix("content-security-policy: "))
            .unwrap_or_else(|| panic!("{method} {path} ({status}): no CSP in {head:?}"));
        for directive in [
            "frame-ancestors 'none'",
            "default-src 'self'",
            "script-src 'self'",
            "object-src 'none'",
            "base-uri 'none'",
        ] {
            assert!(
                csp.split(';').any(|d| d.trim() == directive),
                "{method} {path}: `{directive}` in {csp}"
            );
        }
        assert!(!csp.contains("unsafe"), "nothing inline or eval: {csp}");
        for line in [
            "x-frame-options: DENY",
            "x-content-type-options: nosniff",
            "referrer-policy: no-referrer",
            "cross-origin-opener-policy: same-origin",
            "cross-origin-resource-policy: same-origin",
        ] {
            assert!(
                has(line),
                "{method} {path} ({status}): `{line}` in {head:?}"
            );
        }
    }
    // The page needs nothing the policy forbids: no inline script, style
    // or handler, and no file from elsewhere.
    let page = String::from_utf8(http(addr, "GET", "/", b"").1).unwrap();
    for inline in [
        "<script>",
        "<style",
        " style=",
        " onload=",
        " onclick=",
        "javascript:",
    ] {
        assert!(!page.contains(inline), "the page holds `{inline}`");
    }
    assert_eq!(
        page.matches("<script").count(),
        page.matches("<script src=").count()
    );
}

/// A scratch folder holding `root/` (the server's) and files beside it.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("armsweep-gui-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("root")).unwrap();
    std::fs::canonicalize(dir).unwrap()
}

/// The request `{"set": {key: path, ...}}` for a URDF or a catalogue.
fn naming(key: &str, path: &str) -> String {
    let set = if key == "robot" {
        serde_json::json!({ "robot": path, "duration": 0.2 })
    } else {
        serde_json::json!({ "motor.catalog": path, "motor.model": "M-120" })
    };
    serde_json::json!({ "set": set }).to_string()
}

/// A path outside the root gets one text, whether the file exists or not,
/// whatever it holds, however it is spelled: nothing tells what is there.
#[test]
fn a_file_outside_the_root_gets_one_refusal_whether_or_not_it_exists() {
    let base = scratch("outside");
    let root = base.join("root");
    let addr = server(Limits {
        root: root.clone(),
        ..Limits::default()
    });
    for (key, name, content) in [
        (
            "robot",
            "secret.urdf",
            "<robot name=\"SECRET-ROBOT\"><link name=\"SECRET\"/></robot>",
        ),
        (
            "motor.catalog",
            "secret.csv",
            "name,SECRET-COLUMN\nSECRET,1\n",
        ),
    ] {
        let file = base.join(name);
        let spellings = [
            file.to_str().unwrap().to_string(),
            format!("../{name}"),
            format!("./sub/../../{name}"),
            format!("{}/../{name}", root.display()),
        ];
        let mut answers = Vec::new();
        for present in [true, false] {
            if present {
                std::fs::write(&file, content).unwrap();
            } else {
                std::fs::remove_file(&file).unwrap();
            }
            for path in &spellings {
                answers.push(post(addr, &naming(key, path)));
            }
        }
        answers.push(post(addr, &naming(key, &format!("/no/such/folder/{name}"))));
        let (status, first) = &answers[0];
        let text = first["error"].as_str().unwrap();
        assert_eq!(*status, 403, "{first}");
        assert!(
            text.contains(&format!("`{key}`")) && text.contains("below"),
            "{text}"
        );
        assert!(
            !text.contains("SECRET") && !text.contains(name),
            "tells nothing: {text}"
        );
        for (i, answer) in answers.iter().enumerate() {
            assert_eq!(answer, &answers[0], "{key}, answer {i}: the same refusal");
        }
    }
    let _ = std::fs::remove_dir_all(base);
}

/// Below the root a file is read (a relative path relative to the root,
/// not the server's working folder), and a missing one says so.
#[test]
fn a_file_below_the_root_is_read_relative_to_the_root() {
    let root = repo();
    let addr = server(Limits {
        root: root.clone(),
        ..Limits::default()
    });
    // The test runs in engine/gui: these paths are the repository's.
    assert!(!Path::new("robots/ur5/ur5.urdf").exists());
    let (status, mut got) = post(addr, &naming("robot", "robots/ur5/ur5.urdf"));
    assert_eq!(status, 200, "{got}");
    got.as_object_mut().unwrap().remove("trace");
    let ur5 = root.join("robots/ur5/ur5.urdf");
    let want = cli_json(&[&format!("robot={}", ur5.display()), "duration=0.2"]);
    assert_eq!(got, want, "simulate's answer for the file below the root");
    let (status, got) = post(addr, &naming("motor.catalog", "motors/illustrative.csv"));
    assert_eq!(status, 200, "{got}");
    assert_eq!(
        got["parameters"]["motor.catalog"],
        "motors/illustrative.csv"
    );
    assert_eq!(got["parameters"]["motor.ra"][0], 1.6, "M-120's Ra: {got}");
    let (status, got) = post(
        addr,
        &naming("motor.catalog", "motors/../motors/illustrative.csv"),
    );
    assert_eq!(status, 200, "`..` that stays below the root: {got}");
    for (key, missing) in [
        ("robot", "robots/none.urdf"),
        ("motor.catalog", "motors/none.csv"),
    ] {
        let (status, got) = post(addr, &naming(key, missing));
        let text = got["error"].as_str().unwrap();
        assert_eq!(status, 400, "{got}");
        assert!(
            text.contains("none.") && !text.contains("reads only files below"),
            "{text}"
        );
    }
}

/// A symlink below the root is followed before the check: out of the root
/// it is refused like any outside path; within the root it is read.
#[cfg(unix)]
#[test]
fn a_symlink_out_of_the_root_is_refused() {
    use std::os::unix::fs::symlink;
    let base = scratch("symlink");
    let root = base.join("root");
    let ur5 = repo().join("robots/ur5/ur5.urdf");
    let catalogue = repo().join("motors/illustrative.csv");
    std::fs::copy(&ur5, root.join("ur5.urdf")).unwrap();
    symlink(&ur5, root.join("out.urdf")).unwrap();
    symlink(&catalogue, root.join("out.csv")).unwrap();
    symlink(base.join("gone.csv"), root.join("dangling.csv")).unwrap();
    symlink(repo().join("motors"), root.join("motors")).unwrap();
    symlink(root.join("ur5.urdf"), root.join("in.urdf")).unwrap();
    std::fs::create_dir(root.join("folder.csv")).unwrap();
    let addr = server(Limits {
        root: root.clone(),
        ..Limits::default()
    });
    let (_, refused_robot) = post(addr, &naming("robot", "nowhere/../../x.urdf"));
    let (_, refused_catalog) = post(addr, &naming("motor.catalog", "../x.csv"));
    for (key, path, refused) in [
        ("robot", "out.urdf", &refused_robot),
        ("motor.catalog", "out.csv", &refused_catalog),
        ("motor.catalog", "dangling.csv", &refused_catalog),
        ("motor.catalog", "motors/illustrative.csv", &refused_catalog),
        ("motor.catalog", "motors/none.csv", &refused_catalog),
    ] {
        let (status, got) = post(addr, &naming(key, path));
        assert_eq!((status, &got), (403, refused), "{path}");
    }
    for path in ["ur5.urdf", "in.urdf", "./in.urdf"] {
        let (status, got) = post(addr, &naming("robot", path));
        assert_eq!(status, 200, "{path}: {got}");
        assert_eq!(got["joints"][0], "shoulder_pan_joint");
    }
    let (status, got) = post(addr, &naming("motor.catalog", "folder.csv"));
    assert_eq!(status, 400, "{got}");
    assert!(
        got["error"]
            .as_str()
            .unwrap()
            .contains("not a regular file"),
        "{got}"
    );
    let _ = std::fs::remove_dir_all(base);
}

/// `Gui::bind` refuses a root that is not a folder.
#[test]
fn the_root_must_be_a_folder() {
    let base = scratch("root-file");
    std::fs::write(base.join("f"), "x").unwrap();
    for dir in [base.join("f"), base.join("none")] {
        let e = Gui::bind(
            0,
            Limits {
                root: dir.clone(),
                ..Limits::default()
            },
        )
        .err();
        assert!(
            matches!(&e, Some(armsweep_gui::GuiError::Root { .. })),
            "{}: {:?}",
            dir.display(),
            e.map(|e| e.to_string())
        );
    }
    let _ = std::fs::remove_dir_all(base);
}
