//! `armsweep gui`: binds, prints the URL and the folder requests may read
//! files below, serves until Ctrl-C.

use std::io::Write;
use std::path::PathBuf;

use super::CliError;
use armsweep_gui::{Gui, GuiError, Limits};

/// `root`: `--root DIR`, the folder whose files requests may name (the
/// working folder when not given).
pub fn serve(port: u16, open: bool, root: Option<PathBuf>) -> Result<(), CliError> {
    let mut limits = Limits::default();
    if let Some(dir) = root {
        limits.root = dir;
    }
    let gui = Gui::bind(port, limits).map_err(|e| match e {
        GuiError::Bind { .. } => CliError::Input(format!(
            "{e}; pick another with --port, or --port 0 for a free one"
        )),
        GuiError::Root { .. } => {
            CliError::Input(format!("{e}; give an existing folder with --root DIR"))
        }
        other => CliError::Runtime(other.to_string()),
    })?;
    let url = format!("http://{}/", gui.addr());
    println!("armsweep gui: {url}  (Ctrl-C stops it)");
    println!(
        "  URDF and catalogue paths are read below {} only (--root DIR to change)",
        gui.root().display()
    );
    let _ = std::io::stdout().flush();
    if open {
        let opener = if cfg!(target_os = "macos") {
            "open"
        } else {
            "xdg-open"
        };
        if std::process::Command::new(opener)
            .arg(&url)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .is_err()
        {
            eprintln!("note: could not run `{opener}`; open {url} yourself");
        }
    }
    // Ctrl-C or SIGTERM sets the flag the server watches; it then stops
    // within a few seconds whatever its workers are doing.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, std::sync::atomic::Ordering::SeqCst))
            .map_err(|e| CliError::Runtime(format!("cannot watch for Ctrl-C: {e}")))?;
    }
    gui.serve_until(stop)
        .map_err(|e| CliError::Runtime(e.to_string()))
}
