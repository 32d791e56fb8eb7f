//! `POST /api/simulate`: one case, validated exactly as `--set` validates
//! it, simulated on a bounded pool, answered with the object
//! `armsweep simulate --json` prints plus a trace for the plots.
//!
//! Request: `{"set": {"trajectory.kind": "tip", "trajectory.tip_radius": 0.6, …}}`.
//! Each value is a number, a string, `true`/`false` or a list of numbers,
//! read as the text after `KEY=` in `--set KEY=VALUE`. Errors are 4xx with
//! `{"error": MESSAGE}`, MESSAGE being what the CLI prints after `error: `.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use axum::body::Body;
use axum::extract::State;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde_json::{json, Value as Json};

use armsweep_study::params::{parse_assignment, resolve, Settings};
use armsweep_study::{case_json, trace_json, Trace};

/// What one request may ask for.
#[derive(Clone, Debug)]
pub struct Limits {
    /// Integration steps (t_f / T1) one case may take.
    pub max_steps: u64,
    /// Largest request body [bytes].
    pub max_body: usize,
    /// Cases simulated at once.
    pub workers: usize,
    /// Requests that may wait for a worker; beyond, 503.
    pub max_waiting: usize,
    /// Trace samples returned (every k-th step, and the last).
    pub trace_points: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_steps: 1_000_000,
            max_body: 64 * 1024,
            workers: std::thread::available_parallelism().map_or(2, |n| n.get()),
            max_waiting: 32,
            trace_points: 2_000,
        }
    }
}

/// A refused request: its HTTP status and the message.
#[derive(Clone, Debug, PartialEq)]
pub struct ApiError {
    pub status: StatusCode,
    pub message: String,
}

impl ApiError {
    pub fn new(status: StatusCode, message: impl Into<String>) -> Self {
        ApiError {
            status,
            message: message.into(),
        }
    }

    fn bad(message: impl Into<String>) -> Self {
        ApiError::new(StatusCode::BAD_REQUEST, message)
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (self.status, axum::Json(json!({ "error": self.message }))).into_response()
    }
}

/// The text `--set KEY=` would carry for a JSON value.
fn as_setting_text(key: &str, v: &Json) -> Result<String, ApiError> {
    Ok(match v {
        Json::Number(n) => n.to_string(),
        Json::String(s) => s.clone(),
        Json::Bool(b) => b.to_string(),
        Json::Array(items) if items.iter().all(Json::is_number) => {
            let parts: Vec<String> = items.iter().map(|x| x.to_string()).collect();
            format!("[{}]", parts.join(", "))
        }
        other => {
            return Err(ApiError::bad(format!(
                "`{key}`: got {other}; expected a number, a string, true/false or a list of numbers"
            )))
        }
    })
}

/// Parses a request body into settings, with `--set`'s parser.
pub fn settings_from_json(body: &[u8]) -> Result<Settings, ApiError> {
    let request: Json = serde_json::from_slice(body).map_err(|e| {
        ApiError::bad(format!(
            "the request body is not JSON ({e}); send {{\"set\": {{\"KEY\": VALUE, ...}}}}"
        ))
    })?;
    let set = match request.as_object() {
        Some(obj) if obj.keys().all(|k| k == "set") => match obj.get("set") {
            None => return Ok(Settings::new()),
            Some(Json::Object(set)) => set.clone(),
            Some(other) => {
                return Err(ApiError::bad(format!(
                    "`set` must be an object of KEY: VALUE, got {other}"
                )))
            }
        },
        _ => {
            return Err(ApiError::bad(
                "expected {\"set\": {\"KEY\": VALUE, ...}} and nothing else; `armsweep params` lists every KEY",
            ))
        }
    };
    let mut settings = Settings::new();
    for (key, value) in &set {
        let text = format!("{key}={}", as_setting_text(key, value)?);
        let (spec, value) = parse_assignment(&text).map_err(|e| ApiError::bad(e.to_string()))?;
        if settings.insert(spec.name, value).is_some() {
            return Err(ApiError::bad(format!(
                "`{}`: set more than once; give it once",
                spec.name
            )));
        }
    }
    Ok(settings)
}

/// Validates, bounds and simulates one request (blocking): the
/// `simulate --json` object with `trace` added.
pub fn simulate_body(body: &[u8], limits: &Limits) -> Result<Json, ApiError> {
    let settings = settings_from_json(body)?;
    let resolved = resolve(&settings).map_err(|e| ApiError::bad(e.to_string()))?;
    let case = &resolved.case;
    let steps = case.periods as u64 * case.steps_per_period as u64;
    if steps > limits.max_steps {
        return Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            format!(
                "this case takes {steps} integration steps (t_f / T1), more than the {} one request may take here; shorten duration or trajectory.move_time, lengthen integration.step, or run it with `armsweep simulate`",
                limits.max_steps
            ),
        ));
    }
    let samples = steps as usize + 1;
    let stride = samples.div_ceil(limits.trace_points.max(1));
    let mut trace = Trace::sampled(case.dof(), resolved.planar_lengths.clone(), stride);
    let outcome = armsweep_core::run_case(case, Some(&mut trace));
    trace.finish();
    let mut out = case_json(&resolved, &outcome);
    out["trace"] = trace_json(&trace, resolved.planar_lengths.as_deref());
    Ok(out)
}

/// The bounded pool: `limits.workers` cases at once, `limits.max_waiting`
/// more queued.
pub struct Pool {
    limits: Limits,
    permits: Arc<tokio::sync::Semaphore>,
    waiting: AtomicUsize,
}

impl Pool {
    pub fn new(limits: Limits) -> Self {
        Pool {
            permits: Arc::new(tokio::sync::Semaphore::new(limits.workers.max(1))),
            limits,
            waiting: AtomicUsize::new(0),
        }
    }
}

pub async fn simulate(State(pool): State<Arc<Pool>>, body: Body) -> Response {
    let limits = pool.limits.clone();
    let bytes = match axum::body::to_bytes(body, limits.max_body).await {
        Ok(b) => b,
        Err(_) => {
            return ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                format!("the request body is larger than {} bytes", limits.max_body),
            )
            .into_response()
        }
    };
    if pool.waiting.fetch_add(1, Ordering::SeqCst) >= limits.max_waiting {
        pool.waiting.fetch_sub(1, Ordering::SeqCst);
        return ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "too many simulations are waiting; try again shortly",
        )
        .into_response();
    }
    let permit = pool.permits.clone().acquire_owned().await;
    pool.waiting.fetch_sub(1, Ordering::SeqCst);
    let Ok(permit) = permit else {
        return ApiError::new(StatusCode::SERVICE_UNAVAILABLE, "the server is stopping")
            .into_response();
    };
    let job = tokio::task::spawn_blocking(move || {
        let _permit = permit;
        simulate_body(&bytes, &limits)
    });
    match job.await {
        Ok(Ok(json)) => axum::Json(json).into_response(),
        Ok(Err(e)) => e.into_response(),
        Err(_) => ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "the simulation failed unexpectedly (a bug: please report the request)",
        )
        .into_response(),
    }
}

pub async fn not_found() -> Response {
    ApiError::new(StatusCode::NOT_FOUND, "no such page; the app is at /").into_response()
}
