//! What a request must carry to be served. The app listens on 127.0.0.1,
//! but a browser visiting any web page can still send requests there:
//!
//! - A "simple" cross-origin POST (`text/plain` or a form body) needs no
//!   preflight, so the API takes only `Content-Type: application/json`
//!   (415 otherwise), which a page can send only after a CORS preflight
//!   this server never grants.
//! - A DNS-rebinding page reaches 127.0.0.1 under its own host name, so
//!   every request must carry `Host: 127.0.0.1:PORT`, `localhost:PORT` or
//!   `[::1]:PORT` with this server's port (403 otherwise).

use axum::extract::Request;
use axum::http::{header, HeaderMap, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use crate::api::ApiError;

/// Whether `host` (a `Host` header's value) names this server on loopback.
pub fn is_loopback_host(host: &str, port: u16) -> bool {
    let (name, given) = match host.rsplit_once(':') {
        // `[::1]` alone has colons inside the brackets only.
        Some((name, p)) if !p.contains(']') => (name, p.parse::<u16>().ok()),
        _ => (host, None),
    };
    let named = matches!(
        name.to_ascii_lowercase().as_str(),
        "127.0.0.1" | "localhost" | "[::1]"
    );
    // Without a port the browser means 80.
    named && given.unwrap_or(80) == port
}

/// Middleware: 403 unless the `Host` header names this server on loopback.
pub async fn loopback_host(port: u16, req: Request, next: Next) -> Response {
    let host = req
        .headers()
        .get(header::HOST)
        .and_then(|h| h.to_str().ok())
        .unwrap_or("");
    if !is_loopback_host(host, port) {
        return ApiError::new(
            StatusCode::FORBIDDEN,
            format!(
                "Host `{host}` is not this server: open http://127.0.0.1:{port}/ (requests must name 127.0.0.1, localhost or [::1] with port {port})"
            ),
        )
        .into_response();
    }
    next.run(req).await
}

/// 415 unless the request says its body is JSON.
pub fn json_content_type(headers: &HeaderMap) -> Result<(), ApiError> {
    let given = headers
        .get(header::CONTENT_TYPE)
        .and_then(|h| h.to_str().ok())
        .unwrap_or("");
    let essence = given.split(';').next().unwrap_or("").trim();
    if essence.eq_ignore_ascii_case("application/json") {
        Ok(())
    } else {
        Err(ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            format!("Content-Type `{given}`: send the body as application/json"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_loopback_names_with_this_port_pass() {
        for ok in [
            "127.0.0.1:8765",
            "localhost:8765",
            "LOCALHOST:8765",
            "[::1]:8765",
        ] {
            assert!(is_loopback_host(ok, 8765), "{ok}");
        }
        for bad in [
            "127.0.0.1",
            "127.0.0.1:80",
            "127.0.0.1:8766",
            "evil.example:8765",
            "localhost.evil.example:8765",
            "127.0.0.2:8765",
            "[::1]",
            "",
            "127.0.0.1:8765:8765",
            "127.0.0.1:99999",
        ] {
            assert!(!is_loopback_host(bad, 8765), "{bad}");
        }
        assert!(is_loopback_host("localhost", 80));
    }
}
