//! The thrusters as actuators over one sampling period: deadband, limits and a first-order lag,
//! in closed form.
//!
//! Over [t_n, t_n + h) the command c is held. Each thruster's target is
//! f* = clamp(c with |c| < deadband set to 0), and its thrust follows
//! T ḟ = f* − f, so f(t_n + s) = f* + (f(t_n) − f*) e^{−s/T} exactly (T = 0: f = f* at once).
//! [`ThrusterBank::period`] returns that law for the plant to integrate and the period's mean
//! wrench, which is what a zero-order-hold model such as the paper's (10) credits as "the τ
//! applied over the period".

use crate::layout::{MAX_THRUSTERS, ThrusterLayout, Thrusts};
use vehicle_kinematics::Vector6;

/// The thrust of every thruster over one period, f(t_n + s) = target + (start − target) e^{−s/T}.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodThrust {
    /// f(t_n) (N).
    pub start: Thrusts,
    /// The target f* after deadband and limits (N).
    pub target: Thrusts,
    /// 1/T per thruster (0 for no lag, handled as an instant step).
    inv_lag: [f64; MAX_THRUSTERS],
    n: usize,
    /// The mean thrust over the period (N).
    pub mean: Thrusts,
    /// f(t_n + h) (N).
    pub end: Thrusts,
    /// Bit i: thruster i's command was at or beyond a limit (clipped).
    pub clipped: u32,
}

impl PeriodThrust {
    /// The thrusts at s ∈ [0, h] after t_n.
    pub fn at(&self, s: f64) -> Thrusts {
        let mut f = self.target;
        for i in 0..self.n {
            if self.inv_lag[i] > 0.0 {
                f[i] += (self.start[i] - self.target[i]) * (-s * self.inv_lag[i]).exp();
            }
        }
        f
    }
}

/// The thrusters' state: the thrust each one produces now.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrusterBank {
    layout: ThrusterLayout,
    thrust: Thrusts,
}

impl ThrusterBank {
    /// Thrusters at rest (zero thrust).
    pub fn new(layout: ThrusterLayout) -> Self {
        Self {
            layout,
            thrust: Thrusts::zeros(),
        }
    }
    /// The layout.
    pub fn layout(&self) -> &ThrusterLayout {
        &self.layout
    }
    /// The thrust now (N).
    pub fn thrust(&self) -> &Thrusts {
        &self.thrust
    }
    /// The wrench now, B f.
    pub fn wrench(&self) -> Vector6 {
        self.layout.wrench(&self.thrust)
    }

    /// The command that makes each thruster's *mean* thrust over the next period of `h` seconds
    /// equal `desired` (before limits): inverting the lag's mean,
    /// mean = f* + (f₀ − f*)φ with φ = (T/h)(1 − e^{−h/T}), gives f* = (desired − f₀φ)/(1 − φ).
    /// A lead (feed-forward) compensation of the lag for a zero-order-hold controller; it needs
    /// the present thrust f₀ (measured, or this model's). Thrusters without lag get `desired`.
    pub fn lag_compensated(&self, desired: &Thrusts, h: f64) -> Thrusts {
        let l = &self.layout;
        let mut c = *desired;
        for i in 0..l.len() {
            let lag = l.lag()[i];
            if lag > 0.0 {
                let phi = -(lag / h) * (-h / lag).exp_m1();
                c[i] = (desired[i] - self.thrust[i] * phi) / (1.0 - phi);
            }
        }
        c
    }

    /// Holds `command` over a period of `h` seconds: the thrust law over it, and the bank moved to
    /// its end.
    pub fn period(&mut self, command: &Thrusts, h: f64) -> PeriodThrust {
        let l = &self.layout;
        let n = l.len();
        let mut target = Thrusts::zeros();
        let mut mean = Thrusts::zeros();
        let mut end = Thrusts::zeros();
        let mut inv_lag = [0.0; MAX_THRUSTERS];
        let mut clipped = 0;
        for i in 0..n {
            let c = if command[i].abs() < l.deadband()[i] {
                0.0
            } else {
                command[i]
            };
            let t = c.clamp(l.lower()[i], l.upper()[i]);
            if c >= l.upper()[i] || c <= l.lower()[i] {
                clipped |= 1 << i;
            }
            target[i] = t;
            let lag = l.lag()[i];
            if lag > 0.0 {
                inv_lag[i] = 1.0 / lag;
                let decay = (-h / lag).exp();
                let d = self.thrust[i] - t;
                end[i] = t + d * decay;
                // (1/h)∫₀ʰ e^{−s/T} ds = (T/h)(1 − e^{−h/T}), via exp_m1 for small h/T.
                mean[i] = t + d * (-(lag / h) * (-h / lag).exp_m1());
            } else {
                end[i] = t;
                mean[i] = t;
            }
        }
        let p = PeriodThrust {
            start: self.thrust,
            target,
            inv_lag,
            n,
            mean,
            end,
            clipped,
        };
        self.thrust = end;
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::ThrusterSpec;
    use crate::model::ThrustModel;

    fn one_axis(lag: f64, deadband: f64) -> ThrusterLayout {
        // Six thrusters, one per DOF, so that B is the identity (a valid, rank-6 layout).
        let mut specs = Vec::new();
        for k in 0..3 {
            let mut d = [0.0; 3];
            d[k] = 1.0;
            specs.push(ThrusterSpec {
                position: [0.0; 3],
                direction: d,
                model: ThrustModel::Limits {
                    forward: 10.0,
                    reverse: 5.0,
                },
                lag,
                deadband,
            });
        }
        for k in 0..3 {
            // A unit moment about axis k: thrust along e_{k+1} at +e_{k+2}... r × d = e_k.
            let (a, b) = ((k + 1) % 3, (k + 2) % 3);
            let mut r = [0.0; 3];
            let mut d = [0.0; 3];
            r[a] = 1.0;
            d[b] = 1.0;
            specs.push(ThrusterSpec {
                position: r,
                direction: d,
                model: ThrustModel::Limits {
                    forward: 10.0,
                    reverse: 5.0,
                },
                lag,
                deadband,
            });
        }
        ThrusterLayout::new(&specs).expect("valid")
    }

    #[test]
    fn lag_follows_the_exponential_and_its_mean_is_the_integral() {
        let mut bank = ThrusterBank::new(one_axis(0.05, 0.0));
        let mut c = Thrusts::zeros();
        c[0] = 8.0;
        let p = bank.period(&c, 0.1);
        // f(h) = 8 (1 − e^{−2}); mean = 8 (1 − (T/h)(1 − e^{−2})).
        let e2 = (-2.0f64).exp();
        assert!((p.end[0] - 8.0 * (1.0 - e2)).abs() < 1e-12);
        assert!((p.mean[0] - 8.0 * (1.0 - 0.5 * (1.0 - e2))).abs() < 1e-12);
        // The mean by the trapezoidal rule over the closed form.
        let n = 20_000;
        let trap: f64 = (0..=n)
            .map(|k| {
                let w = if k == 0 || k == n { 0.5 } else { 1.0 };
                w * p.at(0.1 * f64::from(k) / f64::from(n))[0]
            })
            .sum::<f64>()
            / f64::from(n);
        assert!((trap - p.mean[0]).abs() < 1e-8, "{trap} vs {}", p.mean[0]);
        assert_eq!(bank.thrust()[0], p.end[0]);
    }

    #[test]
    fn deadband_zeroes_small_commands_and_limits_clip_per_side() {
        let mut bank = ThrusterBank::new(one_axis(0.0, 0.5));
        let mut c = Thrusts::zeros();
        c[0] = 0.4;
        c[1] = 12.0;
        c[2] = -7.0;
        c[3] = -0.6;
        let p = bank.period(&c, 0.1);
        assert_eq!(p.mean[0], 0.0);
        assert_eq!(p.mean[1], 10.0);
        assert_eq!(p.mean[2], -5.0);
        assert_eq!(p.mean[3], -0.6);
        assert_eq!(p.clipped, 0b110);
    }
}
