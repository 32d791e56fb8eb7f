//! armsweep-gui: `armsweep gui`, a local web app for one case at a time,
//! built for the source paper's RRR case study (docs/gui.md).
//!
//! - [`api`]: `POST /api/simulate`, `{"set": {KEY: VALUE, …}}` in, the
//!   `armsweep simulate --json` object plus a trace out; the same parameter
//!   names and validation as `--set`, bounded work and a bounded pool.
//! - [`assets`]: the page, its script and the vendored uPlot, embedded in
//!   the binary; nothing else is served and nothing is read from disk.
//! - [`Gui`]: binds 127.0.0.1 only and serves until interrupted.
//!
//! Like every library crate of armsweep it never prints or exits: the
//! binary prints the URL and maps errors to exit codes.

pub mod api;
pub mod assets;

use std::net::{Ipv4Addr, SocketAddr};
use std::sync::Arc;

use axum::routing::{get, post};
use axum::Router;

pub use api::{ApiError, Limits};

/// Why the server could not start or stopped.
#[derive(Debug, thiserror::Error)]
pub enum GuiError {
    #[error("cannot listen on 127.0.0.1:{port}: {source}")]
    Bind { port: u16, source: std::io::Error },
    #[error("the server failed: {0}")]
    Serve(std::io::Error),
}

/// A bound, not yet serving, web app.
pub struct Gui {
    runtime: tokio::runtime::Runtime,
    listener: tokio::net::TcpListener,
    limits: Limits,
}

impl Gui {
    /// Binds `127.0.0.1:port` (0 picks a free port).
    pub fn bind(port: u16, limits: Limits) -> Result<Gui, GuiError> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .map_err(GuiError::Serve)?;
        let listener = runtime
            .block_on(tokio::net::TcpListener::bind((Ipv4Addr::LOCALHOST, port)))
            .map_err(|source| GuiError::Bind { port, source })?;
        Ok(Gui {
            runtime,
            listener,
            limits,
        })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.listener
            .local_addr()
            .expect("a bound listener has an address")
    }

    /// Serves until Ctrl-C (SIGINT) or SIGTERM; then returns `Ok`.
    pub fn serve_until_interrupted(self) -> Result<(), GuiError> {
        let app = router(self.limits);
        let Gui {
            runtime, listener, ..
        } = self;
        runtime.block_on(async move {
            axum::serve(listener, app)
                .with_graceful_shutdown(interrupted())
                .await
                .map_err(GuiError::Serve)
        })
    }
}

/// The routes: the embedded assets and the API; everything else is a 404.
pub fn router(limits: Limits) -> Router {
    let state = Arc::new(api::Pool::new(limits));
    Router::new()
        .route("/api/simulate", post(api::simulate))
        .with_state(state)
        .route("/", get(assets::index))
        .route("/{*path}", get(assets::file))
        .fallback(api::not_found)
}

async fn interrupted() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
}
