//! `POST /api/simulate`: one case, validated exactly as `--set` validates
//! it, simulated on a bounded pool, answered with the object
//! `armsweep simulate --json` prints plus a trace for the plots.
//!
//! Request: `{"set": {"trajectory.kind": "tip", "trajectory.tip_radius": 0.6, …}}`.
//! Each value is a number, a string, `true`/`false` or a list of numbers,
//! read as the text after `KEY=` in `--set KEY=VALUE`. Errors are 4xx with
//! `{"error": MESSAGE}`, MESSAGE being what the CLI prints after `error: `.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use axum::body::Body;
use axum::extract::State;
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use serde_json::{json, Value as Json};

use armsweep_study::params::{parse_assignment, resolve, Settings};
use armsweep_study::{case_json, trace_json, Trace};

/// What one request may ask for.
#[derive(Clone, Debug)]
pub struct Limits {
    /// Steps one case may take ([`armsweep_core::CaseModel::work_steps`]:
    /// plant and prediction RK4 steps plus control periods).
    pub max_steps: u64,
    /// How long a client may take to send a request's headers.
    pub header_timeout: Duration,
    /// How long a client may take to send its body after its headers.
    pub body_timeout: Duration,
    /// Largest request body [bytes].
    pub max_body: usize,
    /// Cases simulated at once.
    pub workers: usize,
    /// Requests that may wait for a worker; beyond, 503.
    pub max_waiting: usize,
    /// Trace samples returned (every k-th step, and the last).
    pub trace_points: usize,
    /// The folder whose files (URDF, catalogue) a request may name
    /// ([`crate::files`]); a relative path is relative to it. By default
    /// the working folder.
    pub root: std::path::PathBuf,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_steps: 1_000_000,
            header_timeout: Duration::from_secs(10),
            body_timeout: Duration::from_secs(10),
            max_body: 64 * 1024,
            workers: std::thread::available_parallelism().map_or(2, |n| n.get()),
            max_waiting: 32,
            trace_points: 2_000,
            root: std::env::current_dir().unwrap_or_else(|_| ".".into()),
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

/// A JSON value whose objects may not repeat a key (serde_json keeps the
/// last of duplicates silently).
struct Unique(Json);

impl<'de> serde::Deserialize<'de> for Unique {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Unique;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a JSON value")
            }
            fn visit_bool<E>(self, b: bool) -> Result<Unique, E> {
                Ok(Unique(Json::Bool(b)))
            }
            fn visit_i64<E>(self, x: i64) -> Result<Unique, E> {
                Ok(Unique(Json::from(x)))
            }
            fn visit_u64<E>(self, x: u64) -> Result<Unique, E> {
                Ok(Unique(Json::from(x)))
            }
            fn visit_f64<E>(self, x: f64) -> Result<Unique, E> {
                Ok(Unique(Json::from(x)))
            }
            fn visit_str<E>(self, s: &str) -> Result<Unique, E> {
                Ok(Unique(Json::String(s.to_owned())))
            }
            fn visit_string<E>(self, s: String) -> Result<Unique, E> {
                Ok(Unique(Json::String(s)))
            }
            fn visit_unit<E>(self) -> Result<Unique, E> {
                Ok(Unique(Json::Null))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<Unique, A::Error> {
                let mut items = Vec::new();
                while let Some(Unique(v)) = a.next_element()? {
                    items.push(v);
                }
                Ok(Unique(Json::Array(items)))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut a: A) -> Result<Unique, A::Error> {
                let mut map = serde_json::Map::new();
                while let Some(key) = a.next_key::<String>()? {
                    let Unique(v) = a.next_value()?;
                    if map.contains_key(&key) {
                        return Err(serde::de::Error::custom(format!(
                            "`{key}` is given more than once; give each key once"
                        )));
                    }
                    map.insert(key, v);
                }
                Ok(Unique(Json::Object(map)))
            }
        }
        d.deserialize_any(V)
    }
}

/// Parses a request body into settings, with `--set`'s parser. Repeated
/// keys (`set` or a parameter, by the same or another spelling) are refused.
pub fn settings_from_json(body: &[u8]) -> Result<Settings, ApiError> {
    let request: Json = serde_json::from_slice::<Unique>(body)
        .map(|u| u.0)
        .map_err(|e| {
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
    simulate_cancellable(body, limits, Arc::new(AtomicBool::new(false)))
}

/// [`simulate_body`], stopping at the next control period once `cancel` is
/// set (the client has gone: nobody reads the answer).
pub fn simulate_cancellable(
    body: &[u8],
    limits: &Limits,
    cancel: Arc<AtomicBool>,
) -> Result<Json, ApiError> {
    let mut settings = settings_from_json(body)?;
    let given = crate::files::admit(&mut settings, &limits.root)?;
    // A request sees the files as they are now (the server outlives edits).
    armsweep_study::robots::forget_input_files();
    let resolved = resolve(&settings).map_err(|e| {
        // The work bound is a refusal of what was asked, as the CLI's exit 2.
        let status = if e.too_much_work {
            StatusCode::UNPROCESSABLE_ENTITY
        } else {
            StatusCode::BAD_REQUEST
        };
        ApiError::new(status, e.to_string())
    })?;
    let case = &resolved.case;
    let steps = case.work_steps();
    if steps > limits.max_steps {
        return Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            format!(
                "this case takes {steps} steps (plant and prediction RK4 steps plus control periods), more than the {} one request may take here; shorten duration or trajectory.move_time, lengthen integration.step or control.prediction_step, or run it with `armsweep simulate`",
                limits.max_steps
            ),
        ));
    }
    let samples = case.periods * case.steps_per_period + 1;
    let stride = samples.div_ceil(limits.trace_points.max(1));
    let mut trace = Trace::sampled(case.dof(), resolved.planar_lengths.clone(), stride)
        .with_currents(matches!(
            case.plant.actuation(),
            armsweep_core::Actuation::DcMotor(_)
        ))
        .cancelled_by(cancel);
    let outcome = armsweep_core::run_case(case, Some(&mut trace));
    trace.finish();
    let mut out = case_json(&resolved, &outcome);
    // A file's path as the request named it, not as it was read (a URDF
    // robot is shown by its name, as `simulate` shows it).
    for named in given {
        let shown = &mut out["parameters"][named.key];
        if shown.as_str() == Some(named.read_at.as_str()) {
            *shown = Json::String(named.given);
        }
    }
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

/// One place in the waiting queue, given back when dropped: also when the
/// client disconnects and its handler is dropped while it waits.
struct Waiting<'a>(&'a AtomicUsize);

impl Drop for Waiting<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Sets its flag when dropped: a handler dropped mid-simulation (its client
/// has gone) cancels the case at its next period.
struct CancelOnDrop(Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

pub async fn simulate(State(pool): State<Arc<Pool>>, headers: HeaderMap, body: Body) -> Response {
    if let Err(e) = crate::guard::json_content_type(&headers) {
        return e.into_response();
    }
    let limits = pool.limits.clone();
    let read = tokio::time::timeout(
        limits.body_timeout,
        axum::body::to_bytes(body, limits.max_body),
    );
    let bytes = match read.await {
        Ok(Ok(b)) => b,
        Ok(Err(e)) => {
            let too_large =
                std::iter::successors(Some(&e as &(dyn std::error::Error + 'static)), |e| {
                    e.source()
                })
                .any(|e| e.to_string().contains("length limit exceeded"));
            return if too_large {
                ApiError::new(
                    StatusCode::PAYLOAD_TOO_LARGE,
                    format!("the request body is larger than {} bytes", limits.max_body),
                )
            } else {
                ApiError::bad(format!(
                    "the request body could not be read ({e}): it ended early or is malformed"
                ))
            }
            .into_response();
        }
        Err(_) => {
            return ApiError::new(
                StatusCode::REQUEST_TIMEOUT,
                format!(
                    "the request body did not arrive within {} s",
                    limits.body_timeout.as_secs_f64()
                ),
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
    let waiting = Waiting(&pool.waiting);
    let permit = pool.permits.clone().acquire_owned().await;
    drop(waiting);
    let Ok(permit) = permit else {
        return ApiError::new(StatusCode::SERVICE_UNAVAILABLE, "the server is stopping")
            .into_response();
    };
    let cancel = CancelOnDrop(Arc::new(AtomicBool::new(false)));
    let flag = cancel.0.clone();
    let job = tokio::task::spawn_blocking(move || {
        let _permit = permit;
        simulate_cancellable(&bytes, &limits, flag)
    });
    let answer = match job.await {
        Ok(Ok(json)) => axum::Json(json).into_response(),
        Ok(Err(e)) => e.into_response(),
        Err(_) => ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "the simulation failed unexpectedly (a bug: please report the request)",
        )
        .into_response(),
    };
    drop(cancel);
    answer
}

/// Requests waiting for a worker now (for tests of the queue's bookkeeping).
impl Pool {
    pub fn waiting(&self) -> usize {
        self.waiting.load(Ordering::SeqCst)
    }
}

pub async fn not_found() -> Response {
    ApiError::new(StatusCode::NOT_FOUND, "no such page; the app is at /").into_response()
}
