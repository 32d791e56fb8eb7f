//! The defaults armsweep gives a URDF arm, which has no motors and no
//! trajectory of its own (docs/model.md section 11, "The defaults"): one
//! generic DC motor per joint, sized from the joint's `<limit>` or, where
//! the file leaves the effort or velocity out (or gives 0, as ROS-Industrial
//! files do), from the arm itself; and a sinusoid that stays inside every
//! joint's limits. Each choice is stated in words, so that `simulate`, its
//! JSON, the GUI and the manifest can say what was assumed.

use armsweep_core::dynamics::{Chain, GRAVITY};
use armsweep_core::{shown, Motor};

use super::urdf::{JointLimit, UrdfArm};

/// The generic motor's supply [V].
pub const SUPPLY: f64 = 48.0;
/// The generic motor's torque and back-EMF constant [N m/A = V s/rad].
const K: f64 = 0.1;
/// The generic motor's viscous friction [N m s/rad].
const BM: f64 = 1e-5;
/// The generic motor's armature inductance [H].
const LA: f64 = 2e-3;
/// The speed taken for a joint whose `<limit velocity>` is missing or not
/// positive [rad/s].
pub const VELOCITY_UNKNOWN: f64 = 2.0;
/// The default trajectory's velocity amplitude where the limits allow it
/// [rad/s], and the frequency it is sized for (`trajectory.omega`'s
/// default) [rad/s].
const AMPLITUDE: f64 = 1.0;
const OMEGA: f64 = 2.0;
/// The margin on the torque an arm without `<limit effort>` is sized for.
pub const EFFORT_MARGIN: f64 = 1.5;

/// A URDF arm's defaults: per joint, the motor, the velocity amplitude of
/// the default sinusoid [rad/s], and what they were sized from, in words.
pub struct UrdfDefaults {
    pub motors: Vec<Motor>,
    pub velocity_amplitude: Vec<f64>,
    /// One sentence per joint: where its motor came from.
    pub motor_origins: Vec<String>,
}

/// The defaults of `arm` (docs/model.md section 11):
///
/// - the velocity amplitude of joint j is the least of 1 rad/s, half its
///   `<limit velocity>` and `0.8 · 2 rad/s ·` half its position range (so
///   that the sinusoid at the default 2 rad/s stays within 80 % of the range
///   about its middle);
/// - the motor is geared so that the back EMF at the `<limit velocity>`
///   (2 rad/s where missing) takes 80 % of the 48 V supply, with a
///   resistance that gives twice the `<limit effort>` at stall; where the
///   effort is missing or not positive, twice [`EFFORT_MARGIN`] times the
///   torque bound of [`torque_bound`] for the default trajectory plus the
///   motor's own ([`motor_own_torque`]) instead.
pub fn urdf_defaults(arm: &UrdfArm) -> UrdfDefaults {
    let n = arm.chain.dof();
    let mut out = UrdfDefaults {
        motors: Vec::with_capacity(n),
        velocity_amplitude: Vec::with_capacity(n),
        motor_origins: Vec::with_capacity(n),
    };
    let amplitudes: Vec<f64> = arm
        .limits
        .iter()
        .map(|l| velocity_amplitude(l.as_ref()))
        .collect();
    let path = path_torques(arm, &amplitudes);
    for j in 0..n {
        let limit = arm.limits[j].as_ref();
        let amplitude = amplitudes[j];
        let given = |x: f64| x.is_finite() && x > 0.0;
        let (speed, speed_said) = match limit.map(|l| l.velocity) {
            Some(v) if given(v) => (v, format!("its <limit velocity> {} rad/s", shown(v))),
            v => (
                VELOCITY_UNKNOWN,
                format!(
                    "{} rad/s, since {}",
                    shown(VELOCITY_UNKNOWN),
                    missing(limit.is_some(), "velocity", v)
                ),
            ),
        };
        // What the default path itself takes at this joint, motor included.
        let needed = path[j] + motor_own_torque(speed, amplitude);
        let (effort, effort_said) = match limit.map(|l| l.effort) {
            Some(e) if given(e) && e >= needed => {
                (e, format!("its <limit effort> {} N m", shown(e)))
            }
            Some(e) if given(e) => (
                EFFORT_MARGIN * needed,
                format!(
                    "{} N m, since its <limit effort> {} N m is below the {} N m the default sinusoid takes at this joint (a counterbalanced arm, or a limit meant for something else): {} x that",
                    shown(round4(EFFORT_MARGIN * needed)),
                    shown(e),
                    shown(round4(needed)),
                    shown(EFFORT_MARGIN),
                ),
            ),
            e => {
                let bound = torque_bound(&arm.chain, j, amplitude);
                let own = motor_own_torque(speed, amplitude);
                let effort = EFFORT_MARGIN * (bound.total() + own).max(needed);
                (
                    effort,
                    format!(
                        "{} N m, sized from the arm since {}: {} x (gravity {} N m with the arm stretched out, no payload, + inertia {} N m at the default trajectory's {} rad/s^2 and {} rad/s, + the motor's own friction and rotor {} N m)",
                        shown(round4(effort)),
                        missing(limit.is_some(), "effort", e),
                        shown(EFFORT_MARGIN),
                        shown(round4(bound.gravity)),
                        shown(round4(bound.inertial)),
                        shown(round4(amplitude * OMEGA)),
                        shown(round4(amplitude)),
                        shown(round4(own)),
                    ),
                )
            }
        };
        let motor = generic_motor(effort, speed);
        out.motor_origins.push(format!(
            "the generic {} V DC motor (docs/model.md section 11), gear ratio {} for {speed_said}, stall torque twice {effort_said}",
            shown(SUPPLY),
            shown(round4(motor.kg)),
        ));
        out.motors.push(motor);
        out.velocity_amplitude.push(amplitude);
    }
    out
}

/// The default centre of a joint's sinusoid [rad]: the middle of its
/// `<limit>`; 0 for a joint without one or a continuous joint (±inf).
pub fn centre(limit: Option<&JointLimit>) -> f64 {
    match limit {
        Some(l) if l.lower.is_finite() && l.upper.is_finite() => 0.5 * (l.lower + l.upper),
        _ => 0.0,
    }
}

/// Samples per period of the default sinusoid in [`path_torques`].
const PATH_SAMPLES: usize = 64;

/// Per joint, the largest |joint torque| [N m] the default sinusoid
/// (`amplitudes` [rad/s] at 2 rad/s about [`centre`], no payload, no
/// friction) takes over one period, by inverse dynamics at
/// [`PATH_SAMPLES`] instants.
fn path_torques(arm: &UrdfArm, amplitudes: &[f64]) -> Vec<f64> {
    let n = amplitudes.len();
    let centres: Vec<f64> = arm.limits.iter().map(|l| centre(l.as_ref())).collect();
    let (mut q, mut qd, mut qdd, mut tau) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut peak = vec![0.0f64; n];
    for k in 0..PATH_SAMPLES {
        let phase = std::f64::consts::TAU * k as f64 / PATH_SAMPLES as f64;
        let (s, c) = phase.sin_cos();
        for j in 0..n {
            q[j] = centres[j] - amplitudes[j] / OMEGA * c;
            qd[j] = amplitudes[j] * s;
            qdd[j] = amplitudes[j] * OMEGA * c;
        }
        armsweep_core::dynamics::rnea(
            &arm.chain,
            &q,
            &qd,
            &qdd,
            armsweep_core::dynamics::Gravity::On,
            &mut tau,
        );
        for j in 0..n {
            peak[j] = peak[j].max(tau[j].abs());
        }
    }
    peak
}

/// Why a limit was not used: the `<limit>` is missing, or its attribute is.
fn missing(has_limit: bool, attribute: &str, value: Option<f64>) -> String {
    match value {
        _ if !has_limit => "the joint has no <limit> (or one of zeros)".to_string(),
        Some(0.0) => format!("its <limit {attribute}> is 0 or missing"),
        Some(v) => format!("its <limit {attribute}> {} is not positive", shown(v)),
        None => format!("its <limit {attribute}> is missing"),
    }
}

/// Four significant digits, for sentences (the values used are exact).
fn round4(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(3 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

/// The default velocity amplitude of a joint [rad/s] (see [`urdf_defaults`]).
fn velocity_amplitude(limit: Option<&JointLimit>) -> f64 {
    let mut a = AMPLITUDE;
    if let Some(l) = limit {
        if l.velocity.is_finite() && l.velocity > 0.0 {
            a = a.min(0.5 * l.velocity);
        }
        let half_range = 0.5 * (l.upper - l.lower);
        if half_range.is_finite() {
            a = a.min(0.8 * OMEGA * half_range);
        }
    }
    a
}

/// An upper bound on the torque joint `j` needs [N m], in two parts.
pub struct TorqueBound {
    /// `|g| Σ_b m_b ρ_b` over the bodies from `j` to the tip, where `ρ_b`
    /// bounds the distance from joint j's axis to body b's centre of mass
    /// at any pose (the joint offsets between them and the centre's offset,
    /// added up: the arm stretched out).
    pub gravity: f64,
    /// `Σ_b (m_b ρ_b² + tr(I_b)/2) · (a + v²)`: a bound on the joint's
    /// inertia at any pose (`tr(I)/2` bounds a body's largest principal
    /// moment) times the trajectory's peak acceleration `a = A ω` plus its
    /// centripetal `v² = A²`.
    pub inertial: f64,
}

impl TorqueBound {
    pub fn total(&self) -> f64 {
        self.gravity + self.inertial
    }
}

/// The torque bound of joint `j` of `chain` under a sinusoid of velocity
/// amplitude `amplitude` [rad/s] at the default 2 rad/s.
pub fn torque_bound(chain: &Chain, j: usize, amplitude: f64) -> TorqueBound {
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let (joints, bodies) = (chain.joints(), chain.bodies());
    let (mut gravity, mut inertia) = (0.0, 0.0);
    // Joint j's origin to body b's frame origin, bounded.
    let mut reach = 0.0;
    for b in j..bodies.len() {
        if b > j {
            reach += norm(joints[b].origin);
        }
        let body = &bodies[b];
        let rho = reach + norm(body.com);
        let trace = body.inertia[0][0] + body.inertia[1][1] + body.inertia[2][2];
        gravity += body.mass * rho;
        inertia += body.mass * rho * rho + 0.5 * trace.max(0.0);
    }
    TorqueBound {
        gravity: GRAVITY * gravity,
        inertial: inertia * (amplitude * OMEGA + amplitude * amplitude),
    }
}

/// The torque the generic motor geared for `speed` [rad/s] spends on
/// itself at the joint under the default sinusoid of `amplitude` [rad/s]
/// [N m]: its viscous friction `Bm Kg² A` at the peak speed plus its rotor
/// `Jm Kg² A ω` at the peak acceleration, with `Jm ≥ Bm / 40` (the
/// bandwidth rule of [`generic_motor`]). A light wrist's links need almost
/// nothing; its motor still does.
fn motor_own_torque(speed: f64, amplitude: f64) -> f64 {
    let kg = gear_ratio(speed);
    BM * kg * kg * amplitude * (1.0 + OMEGA / 40.0)
}

/// The generic motor's gear ratio for a joint speed [rad/s]: the back EMF
/// at that speed takes 80 % of the supply.
fn gear_ratio(speed: f64) -> f64 {
    0.8 * SUPPLY / (K * speed)
}

/// The generic motor of a joint (docs/model.md section 11): a 48 V supply,
/// motor constant 0.1 N m/A, geared so that the back EMF at `speed` [rad/s]
/// takes 80 % of the supply, with an armature resistance that gives twice
/// `effort` [N m] at stall, and a rotor inertia for a no-load bandwidth of
/// 40 rad/s (which keeps the default RK4 prediction, T2 = T = 0.05 s,
/// stable: |R(-40 T2)| < 1).
pub fn generic_motor(effort: f64, speed: f64) -> Motor {
    let kg = gear_ratio(speed);
    let ra = kg * K * SUPPLY / (2.0 * effort);
    let jm = (BM + K * K / ra) / 40.0;
    Motor {
        ra,
        la: LA,
        ki: K,
        kb: K,
        jm,
        bm: BM,
        kg,
        vmax: SUPPLY,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use armsweep_core::dynamics::{planar_chain, PlanarLink};

    fn limit(lower: f64, upper: f64, effort: f64, velocity: f64) -> JointLimit {
        JointLimit {
            lower,
            upper,
            effort,
            velocity,
        }
    }

    #[test]
    fn the_amplitude_keeps_to_half_the_speed_limit_and_the_range() {
        assert_eq!(velocity_amplitude(None), 1.0);
        assert_eq!(velocity_amplitude(Some(&limit(-3.0, 3.0, 10.0, 3.0))), 1.0);
        // A Kinova-like 0.63 rad/s limit: half of it.
        assert_eq!(
            velocity_amplitude(Some(&limit(-3.0, 3.0, 10.0, 0.63))),
            0.315
        );
        // A 0.2 rad half range: 0.8 · 2 · 0.2 = 0.32 rad/s, whose
        // excursion 0.32 / 2 = 0.16 rad is 80 % of it.
        let a = velocity_amplitude(Some(&limit(-0.2, 0.2, 10.0, 3.0)));
        assert!((a - 0.32).abs() < 1e-15, "{a}");
        // Velocity 0 is unknown, not a limit; a continuous joint has no range.
        assert_eq!(
            velocity_amplitude(Some(&limit(f64::NEG_INFINITY, f64::INFINITY, 0.0, 0.0))),
            1.0
        );
    }

    #[test]
    fn the_gravity_bound_is_the_stretched_out_arm() {
        // Two planar links: the shoulder's bound is |g| (m1 c1 + m2 (l1 + c2)),
        // the static torque of the arm held horizontal.
        let links = [
            PlanarLink {
                length: 0.5,
                mass: 6.0,
                com: 0.25,
                inertia: 0.125,
            },
            PlanarLink {
                length: 0.4,
                mass: 3.0,
                com: 0.2,
                inertia: 0.04,
            },
        ];
        let chain = planar_chain(&links, &[0.0, 0.0]);
        let b = torque_bound(&chain, 0, 1.0);
        let expected = 9.81 * (6.0 * 0.25 + 3.0 * (0.5 + 0.2));
        assert!(
            (b.gravity - expected).abs() < 1e-12,
            "{} {expected}",
            b.gravity
        );
        let b2 = torque_bound(&chain, 1, 1.0);
        assert!((b2.gravity - 9.81 * 3.0 * 0.2).abs() < 1e-12);
        // The horizontal arm's gravity torque reaches the bound exactly.
        let mut tau = [0.0; 2];
        armsweep_core::dynamics::rnea(
            &chain,
            &[0.0, 0.0],
            &[0.0, 0.0],
            &[0.0, 0.0],
            armsweep_core::dynamics::Gravity::On,
            &mut tau,
        );
        assert!(tau[0].abs() <= b.gravity * (1.0 + 1e-12), "{tau:?}");
        assert!(b.inertial > 0.0);
    }

    #[test]
    fn the_generic_motor_meets_its_two_sizing_rules() {
        let m = generic_motor(87.0, 2.175);
        // Back EMF at the limit speed: 80 % of the supply.
        assert!((m.kb * m.kg * 2.175 - 0.8 * SUPPLY).abs() < 1e-12);
        // Stall torque at the joint: twice the effort.
        assert!((m.ki * m.kg * SUPPLY / m.ra - 2.0 * 87.0).abs() < 1e-9);
    }
}
