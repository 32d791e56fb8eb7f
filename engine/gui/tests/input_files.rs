//! The files a request names (`robot`, `motor.catalog`) are read as
//! untrusted input (issue 33): a URDF nested 20,000 deep killed the server
//! with a stack overflow, and a FIFO hung the worker that read it. Each is
//! now a 4xx answer, and the server goes on answering.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::time::Duration;

use armsweep_gui::{Gui, Limits};
use serde_json::Value;

/// An empty folder for this test's files (the server's root).
fn root(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("armsweep-gui-inputs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::canonicalize(d).unwrap()
}

/// A server on a free port, reading files below `root`.
fn server(root: &Path) -> SocketAddr {
    let gui = Gui::bind(
        0,
        Limits {
            root: root.to_path_buf(),
            ..Limits::default()
        },
    )
    .expect("binds 127.0.0.1:0");
    let addr = gui.addr();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    std::thread::spawn(move || gui.serve_until(stop));
    addr
}

/// `POST /api/simulate` with `{"set": set}`: (status, JSON answer).
fn simulate(addr: SocketAddr, set: Value) -> (u16, Value) {
    let body = serde_json::json!({ "set": set }).to_string();
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    write!(
        s,
        "POST /api/simulate HTTP/1.1\r\nHost: 127.0.0.1:{}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        addr.port(),
        body.len()
    )
    .unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).expect("an answer within 60 s");
    let text = String::from_utf8_lossy(&raw);
    let status = text[9..12].parse().unwrap();
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n").unwrap() + 4;
    (status, serde_json::from_slice(&raw[split..]).expect("JSON"))
}

fn error_of(answer: &Value) -> &str {
    answer["error"].as_str().unwrap_or_default()
}

#[test]
fn hostile_urdf_and_catalogue_files_get_an_answer_and_the_server_stays_up() {
    let root = root("hostile");
    std::fs::write(
        root.join("deep.urdf"),
        format!(
            "<robot name=\"r\">{}{}</robot>",
            "<a>".repeat(20_000),
            "</a>".repeat(20_000)
        ),
    )
    .unwrap();
    std::fs::write(
        root.join("unclosed.urdf"),
        format!("<robot name=\"r\">\n{}", "<joint \n".repeat(500_000)),
    )
    .unwrap();
    std::fs::File::create(root.join("big.csv"))
        .unwrap()
        .set_len(200 << 20)
        .unwrap();
    let addr = server(&root);
    let (status, got) = simulate(addr, serde_json::json!({ "robot": "deep.urdf" }));
    assert_eq!(status, 400, "{got}");
    assert!(error_of(&got).contains("nest more than 100 deep"), "{got}");
    let (status, got) = simulate(addr, serde_json::json!({ "robot": "unclosed.urdf" }));
    assert_eq!(status, 400, "{got}");
    assert!(error_of(&got).contains(":2: not well-formed XML"), "{got}");
    let (status, got) = simulate(
        addr,
        serde_json::json!({ "motor.catalog": "big.csv", "motor.model": "A" }),
    );
    assert_eq!(status, 400, "{got}");
    assert!(error_of(&got).contains("more than the 16 MiB"), "{got}");
    // Two FIFOs at once: both answered, and the server still simulates.
    #[cfg(unix)]
    {
        let made = std::process::Command::new("mkfifo")
            .arg(root.join("a.urdf"))
            .arg(root.join("b.urdf"))
            .status()
            .unwrap();
        assert!(made.success());
        let both: Vec<_> = ["a.urdf", "b.urdf"]
            .map(|name| {
                std::thread::spawn(move || simulate(addr, serde_json::json!({ "robot": name })))
            })
            .into_iter()
            .map(|t| t.join().unwrap())
            .collect();
        for (status, got) in both {
            assert_eq!(status, 400, "{got}");
            assert!(error_of(&got).contains("not a regular file"), "{got}");
        }
    }
    let (status, got) = simulate(
        addr,
        serde_json::json!({ "robot": "planar2r", "duration": 0.2 }),
    );
    assert_eq!(status, 200, "{got}");
}
