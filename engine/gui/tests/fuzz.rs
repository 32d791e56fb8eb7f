//! The API under random bodies and headers (issue 19): every answer is a
//! well-formed HTTP response with a 2xx/4xx status and, for a refusal, a
//! JSON error; nothing is a 5xx, and the server is up afterwards.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use armsweep_gui::{Gui, Limits};
use proptest::prelude::*;

/// One server for every generated case (small work bound: cases are quick).
fn addr() -> SocketAddr {
    static ADDR: OnceLock<SocketAddr> = OnceLock::new();
    *ADDR.get_or_init(|| {
        let gui = Gui::bind(
            0,
            Limits {
                max_steps: 20_000,
                header_timeout: Duration::from_secs(1),
                body_timeout: Duration::from_secs(1),
                ..Limits::default()
            },
        )
        .unwrap();
        let addr = gui.addr();
        std::thread::spawn(move || gui.serve_until(Arc::new(AtomicBool::new(false))));
        addr
    })
}

/// Sends raw bytes; the status code of the answer (None if there was none).
fn send(raw: &[u8]) -> (Option<u16>, Vec<u8>) {
    let mut s = TcpStream::connect(addr()).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    // The write side stays open: hyper takes a half-closed connection for a
    // client that has gone. A body shorter than its Content-Length is
    // answered by the body timeout.
    let _ = s.write_all(raw);
    let mut answer = Vec::new();
    let _ = s.read_to_end(&mut answer);
    let text = String::from_utf8_lossy(&answer);
    let status = text
        .strip_prefix("HTTP/1.1 ")
        .and_then(|r| r.get(..3))
        .and_then(|c| c.parse().ok());
    let body = answer
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .map(|i| answer[i + 4..].to_vec())
        .unwrap_or_default();
    (status, body)
}

fn key() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("control.period".to_string()),
        Just("control.prediction_step".to_string()),
        Just("duration".to_string()),
        Just("robot".to_string()),
        Just("trajectory.kind".to_string()),
        Just("trajectory.tip_radius".to_string()),
        Just("motor.gear_ratio".to_string()),
        Just("payload_error".to_string()),
        Just("integration.step".to_string()),
        Just("actuator".to_string()),
        "[a-z._]{0,12}",
    ]
}

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|x| if x.is_finite() {
            format!("{x:e}")
        } else {
            "1e999".into()
        }),
        (-1000i64..1000).prop_map(|x| x.to_string()),
        (0.0001f64..10.0).prop_map(|x| x.to_string()),
        Just("\"planar3r\"".to_string()),
        Just("\"tip\"".to_string()),
        Just("\"ideal\"".to_string()),
        "\"[a-z0-9 ]{0,8}\"",
        Just("true".to_string()),
        Just("null".to_string()),
        Just("[1, 2, 3]".to_string()),
        Just("[20, 30]".to_string()),
        Just("{\"a\": 1}".to_string()),
        Just("[[1]]".to_string()),
    ]
}

fn body() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        proptest::collection::vec(any::<u8>(), 0..200),
        proptest::collection::vec((key(), value()), 0..5).prop_map(|pairs| {
            let inner: Vec<String> = pairs.iter().map(|(k, v)| format!("\"{k}\": {v}")).collect();
            format!("{{\"set\": {{{}}}}}", inner.join(", ")).into_bytes()
        }),
        "[ -~]{0,80}".prop_map(String::into_bytes),
        Just(b"{\"set\": {}, \"set\": {}}".to_vec()),
        Just(b"{\"other\": 1}".to_vec()),
    ]
}

fn content_type() -> impl Strategy<Value = Option<String>> {
    prop_oneof![
        Just(Some("application/json".to_string())),
        Just(Some("application/json; charset=utf-8".to_string())),
        Just(Some("text/plain".to_string())),
        Just(Some("application/x-www-form-urlencoded".to_string())),
        Just(None),
        "[ -~]{0,30}".prop_map(Some),
    ]
}

fn host() -> impl Strategy<Value = Option<String>> {
    let port = addr().port();
    prop_oneof![
        Just(Some(format!("127.0.0.1:{port}"))),
        Just(Some(format!("localhost:{port}"))),
        Just(Some("127.0.0.1".to_string())),
        Just(Some(format!("evil.example:{port}"))),
        Just(None),
        "[ -~]{0,30}".prop_map(Some),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]
    #[test]
    fn every_request_gets_a_4xx_or_an_answer(body in body(), ct in content_type(), host in host(), path in prop_oneof![Just("/api/simulate"), Just("/"), Just("/x")], length_lies in proptest::bool::weighted(0.1)) {
        let mut head = format!("POST {path} HTTP/1.1\r\n");
        if let Some(h) = &host {
            head.push_str(&format!("Host: {h}\r\n"));
        }
        if let Some(c) = &ct {
            head.push_str(&format!("Content-Type: {c}\r\n"));
        }
        // A declared length longer than the body: the body timeout answers.
        let declared = if length_lies { body.len() + 7 } else { body.len() };
        head.push_str(&format!("Content-Length: {declared}\r\nConnection: close\r\n\r\n"));
        let mut raw = head.into_bytes();
        raw.extend_from_slice(&body);
        let (status, answer) = send(&raw);
        let status = status.expect("an HTTP answer");
        prop_assert!(
            matches!(status, 200 | 400 | 403 | 404 | 405 | 408 | 413 | 415 | 422),
            "status {status} for {:?}: {}", String::from_utf8_lossy(&raw), String::from_utf8_lossy(&answer)
        );
        if status != 200 && status != 405 {
            let json: serde_json::Value = serde_json::from_slice(&answer).expect("a JSON error");
            prop_assert!(json["error"].is_string());
        }
    }
}

#[test]
fn the_server_is_up_after_the_fuzzing() {
    let port = addr().port();
    let body = br#"{"set": {"duration": 1}}"#;
    let raw = format!("POST /api/simulate HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n", body.len());
    let mut r = raw.into_bytes();
    r.extend_from_slice(body);
    assert_eq!(send(&r).0, Some(200));
}
