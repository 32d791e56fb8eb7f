//! `armsweep gui`: binds, prints the URL, serves until Ctrl-C.

use std::io::Write;

use super::CliError;
use armsweep_gui::{Gui, GuiError, Limits};

pub fn serve(port: u16, open: bool) -> Result<(), CliError> {
    let gui = Gui::bind(port, Limits::default()).map_err(|e| match e {
        GuiError::Bind { .. } => CliError::Input(format!(
            "{e}; pick another with --port, or --port 0 for a free one"
        )),
        other => CliError::Runtime(other.to_string()),
    })?;
    let url = format!("http://{}/", gui.addr());
    println!("armsweep gui: {url}  (Ctrl-C stops it)");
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
