//! armsweep-gui: `armsweep gui`, a local web app for one case at a time,
//! built for the source paper's RRR case study (docs/gui.md).
//!
//! - [`api`]: `POST /api/simulate`, `{"set": {KEY: VALUE, …}}` in, the
//!   `armsweep simulate --json` object plus a trace out; the same parameter
//!   names and validation as `--set`, bounded work and a bounded pool.
//! - [`guard`]: what every request must carry (a loopback `Host`, and for
//!   the API a JSON body), so that other web pages cannot drive it.
//! - [`headers`]: what every response carries (a Content-Security-Policy
//!   with `frame-ancestors 'none'`, `X-Frame-Options: DENY`, …), so that
//!   other web pages cannot frame it or read it.
//! - [`files`]: the files a request may name (a URDF, a catalogue) must lie
//!   below the server's root folder ([`Limits::root`]); any other path gets
//!   one refusal that says nothing about it.
//! - [`assets`]: the page, its script and the vendored uPlot, embedded in
//!   the binary; nothing else is served and nothing is read from disk.
//! - [`Gui`]: binds 127.0.0.1 only and serves until told to stop.
//!
//! Like every library crate of armsweep it never prints, exits or installs
//! signal handlers: the binary prints the URL, turns Ctrl-C into the stop
//! flag [`Gui::serve_until`] watches, and maps errors to exit codes.

pub mod api;
pub mod assets;
pub mod files;
pub mod guard;
pub mod headers;

use std::net::{Ipv4Addr, SocketAddr};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use axum::routing::{get, post};
use axum::Router;

pub use api::{ApiError, Limits};

/// After the stop flag is set, connections get this long to finish before
/// they are dropped; simulations still running are abandoned.
pub const SHUTDOWN_GRACE: Duration = Duration::from_secs(2);

/// Why the server could not start or stopped.
#[derive(Debug, thiserror::Error)]
pub enum GuiError {
    #[error("cannot listen on 127.0.0.1:{port}: {source}")]
    Bind { port: u16, source: std::io::Error },
    #[error("the server failed: {0}")]
    Serve(std::io::Error),
    #[error("cannot serve files below `{dir}`: {source}")]
    Root {
        dir: std::path::PathBuf,
        source: std::io::Error,
    },
}

/// A bound, not yet serving, web app.
pub struct Gui {
    runtime: tokio::runtime::Runtime,
    listener: tokio::net::TcpListener,
    limits: Limits,
}

impl Gui {
    /// Binds `127.0.0.1:port` (0 picks a free port). `limits.root` must be
    /// a folder; it is kept as its canonical path.
    pub fn bind(port: u16, mut limits: Limits) -> Result<Gui, GuiError> {
        let root_error = |source| GuiError::Root {
            dir: limits.root.clone(),
            source,
        };
        let root = std::fs::canonicalize(&limits.root).map_err(root_error)?;
        if !root.is_dir() {
            return Err(root_error(std::io::Error::new(
                std::io::ErrorKind::NotADirectory,
                "not a folder",
            )));
        }
        limits.root = root;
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

    /// The folder whose files requests may name (canonical).
    pub fn root(&self) -> &std::path::Path {
        &self.limits.root
    }

    /// Serves until `stop` is set (checked every 100 ms), then stops
    /// accepting, lets open connections finish for [`SHUTDOWN_GRACE`] and
    /// returns, whatever the workers are doing: within about 3 s.
    pub fn serve_until(self, stop: Arc<AtomicBool>) -> Result<(), GuiError> {
        let port = self.addr().port();
        let header_timeout = self.limits.header_timeout;
        let app = router(self.limits, port);
        let Gui {
            runtime, listener, ..
        } = self;
        let result = runtime.block_on(serve(listener, app, header_timeout, stop));
        // Blocking simulations still running are not waited for.
        runtime.shutdown_timeout(Duration::from_millis(200));
        result
    }
}

/// The accept loop: each connection is HTTP/1, and a request whose headers
/// take longer than `header_timeout` is dropped.
async fn serve(
    listener: tokio::net::TcpListener,
    app: Router,
    header_timeout: Duration,
    stop: Arc<AtomicBool>,
) -> Result<(), GuiError> {
    use hyper_util::rt::{TokioIo, TokioTimer};
    let (close_tx, close_rx) = tokio::sync::watch::channel(false);
    let mut connections = tokio::task::JoinSet::new();
    let mut tick = tokio::time::interval(Duration::from_millis(100));
    loop {
        tokio::select! {
            accepted = listener.accept() => {
                let stream = match accepted {
                    Ok((stream, _)) => stream,
                    // Out of file descriptors and the like: wait, don't spin.
                    Err(_) => {
                        tokio::time::sleep(Duration::from_millis(50)).await;
                        continue;
                    }
                };
                let service = hyper_util::service::TowerToHyperService::new(app.clone());
                let mut close = close_rx.clone();
                connections.spawn(async move {
                    let conn = hyper::server::conn::http1::Builder::new()
                        .timer(TokioTimer::new())
                        .header_read_timeout(header_timeout)
                        .serve_connection(TokioIo::new(stream), service);
                    tokio::pin!(conn);
                    tokio::select! {
                        _ = conn.as_mut() => {}
                        _ = close.changed() => {
                            conn.as_mut().graceful_shutdown();
                            let _ = tokio::time::timeout(SHUTDOWN_GRACE, conn).await;
                        }
                    }
                });
            }
            _ = tick.tick() => {
                if stop.load(Ordering::SeqCst) {
                    break;
                }
            }
            Some(_) = connections.join_next(), if !connections.is_empty() => {}
        }
    }
    drop(listener);
    let _ = close_tx.send(true);
    let _ = tokio::time::timeout(SHUTDOWN_GRACE + Duration::from_millis(500), async {
        while connections.join_next().await.is_some() {}
    })
    .await;
    connections.abort_all();
    Ok(())
}

/// The routes: the embedded assets and the API; everything else is a 404.
/// Every request must name the server by a loopback `Host` with `port`
/// ([`guard::loopback_host`]); every response, refusals included, carries
/// [`headers::SECURITY_HEADERS`].
pub fn router(limits: Limits, port: u16) -> Router {
    let state = Arc::new(api::Pool::new(limits));
    Router::new()
        .route("/api/simulate", post(api::simulate))
        .with_state(state)
        .route("/", get(assets::index))
        .route("/{*path}", get(assets::file))
        .fallback(api::not_found)
        .layer(axum::middleware::from_fn(move |req, next| {
            guard::loopback_host(port, req, next)
        }))
        .layer(axum::middleware::from_fn(headers::secure))
}
