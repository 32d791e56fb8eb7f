//! Separately excited DC motors through ideal gears (docs/model.md section 2).
//!
//! Conventions: motor angle `theta_m = Kg q`, joint torque `tau = Kg tau_L`.
//! Every quantity is per joint, index = joint index.

/// One DC motor's constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motor {
    /// Armature resistance Ra [Ω].
    pub ra: f64,
    /// Armature inductance La [H].
    pub la: f64,
    /// Torque constant Ki [N m/A].
    pub ki: f64,
    /// Back-EMF constant Kb [V s/rad].
    pub kb: f64,
    /// Rotor inertia Jm [kg m^2].
    pub jm: f64,
    /// Motor-side viscous friction Bm [N m s/rad].
    pub bm: f64,
    /// Gear ratio Kg (motor turns per joint turn, > 0).
    pub kg: f64,
    /// Supply limit: the applied voltage is clipped to ±Vmax [V].
    pub vmax: f64,
}

impl Motor {
    /// Total motor-side damping with the electrical loop closed through Ra:
    /// `Bm + Ki Kb / Ra` [N m s/rad].
    pub fn damping(&self) -> f64 {
        self.bm + self.ki * self.kb / self.ra
    }

    /// No-load mechanical bandwidth `(Bm + Ki Kb/Ra) / Jm` [rad/s].
    pub fn bandwidth_no_load(&self) -> f64 {
        self.damping() / self.jm
    }

    /// Loaded mechanical bandwidth with the link inertia `m_jj` [kg m^2] seen
    /// through the gear: `(Bm + Ki Kb/Ra) / (Jm + m_jj / Kg^2)` [rad/s].
    pub fn bandwidth_loaded(&self, m_jj: f64) -> f64 {
        self.damping() / (self.jm + m_jj / (self.kg * self.kg))
    }

    /// Electrical bandwidth `Ra / La` [rad/s].
    pub fn bandwidth_electrical(&self) -> f64 {
        self.ra / self.la
    }

    /// The rotor inertia that gives no-load bandwidth `bandwidth` [rad/s].
    pub fn jm_for_bandwidth(&self, bandwidth: f64) -> f64 {
        self.damping() / bandwidth
    }
}
