//! What every response carries so that no other web page can frame the
//! app, run script in it, or read what it serves (docs/gui.md, "Security"):
//!
//! - [`CONTENT_SECURITY_POLICY`]: the page's own files only (no inline
//!   script or style, no plugins, no `<base>`), requests to this server
//!   only, and `frame-ancestors 'none'`: no page may frame it.
//! - `X-Frame-Options: DENY`: the same for browsers without CSP level 2.
//! - `X-Content-Type-Options: nosniff`: a JSON error quoting a request is
//!   never read as HTML or script.
//! - `Referrer-Policy: no-referrer`: a `?set=` link's file paths go nowhere.
//! - `Cross-Origin-Opener-Policy` and `Cross-Origin-Resource-Policy`
//!   `same-origin`: a page that opens the app gets no handle on its window,
//!   and no other origin may load its files as scripts or images.

use axum::extract::Request;
use axum::http::{header, HeaderName, HeaderValue};
use axum::middleware::Next;
use axum::response::Response;

/// The page's policy: everything from its own origin, nothing inline.
pub const CONTENT_SECURITY_POLICY: &str = "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self'; connect-src 'self'; object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'";

/// (header, value) set on every response.
pub const SECURITY_HEADERS: &[(&str, &str)] = &[
    ("content-security-policy", CONTENT_SECURITY_POLICY),
    ("x-frame-options", "DENY"),
    ("x-content-type-options", "nosniff"),
    ("referrer-policy", "no-referrer"),
    ("cross-origin-opener-policy", "same-origin"),
    ("cross-origin-resource-policy", "same-origin"),
];

/// Middleware: adds [`SECURITY_HEADERS`] to whatever the inner service
/// answered (pages, API answers, every refusal), replacing any it set.
pub async fn secure(req: Request, next: Next) -> Response {
    let mut response = next.run(req).await;
    let headers = response.headers_mut();
    for (name, value) in SECURITY_HEADERS {
        headers.insert(
            HeaderName::from_static(name),
            HeaderValue::from_static(value),
        );
    }
    // The API's answers depend on the request: never reuse one.
    if !headers.contains_key(header::CACHE_CONTROL) {
        headers.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    }
    response
}
