//! Reference paths: a chain of segments from a start pose, and the reference η_r(t), η̇_r(t) they
//! define.
//!
//! Each `Move` blends from the pose where the previous segment ended to its target with the
//! minimum-jerk profile σ(u) = 10u³ − 15u⁴ + 6u⁵, u = (t − t₀)/T: η_r, η̇_r and η̈_r are continuous
//! (C², zero velocity and acceleration at both ends) and η̇_r is analytic. `Hold` keeps the pose.
//! `Sway` adds a smooth oscillation (e.g. of roll and pitch) on top of a held pose, tapered in and
//! out so the chain stays C². `Circle` is a circle or helix timed by a minimum-jerk angle profile.

use serde::{Deserialize, Serialize};
use sg_adaptive::ReferencePoint;
use vehicle_dynamics::{Eta, Vector6};

/// One piece of the reference path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Segment {
    /// Keep the current pose for `duration` seconds.
    Hold {
        /// Seconds.
        duration: f64,
    },
    /// Minimum-jerk blend to `to` = [x, y, z, φ, θ, ψ] over `duration` seconds.
    Move {
        /// Target pose (m, rad).
        to: [f64; 6],
        /// Seconds.
        duration: f64,
    },
    /// A circle (or helix) in the horizontal plane from the current pose, timed by a minimum-jerk
    /// profile of the angle (at rest at both ends): `turns` turns (> 0 clockwise seen from above,
    /// i.e. ψ increasing in NED; < 0 anticlockwise) of radius `radius`, changing depth by `rise`
    /// (m, > 0 descends). `heading`: `Along` the path (the centre abeam, on the side of the turn)
    /// or `Inward`, facing the centre (which is then ahead: an inspection orbit around a pile).
    /// Roll and pitch are held.
    Circle {
        /// Radius (m).
        radius: f64,
        /// Turns (signed).
        turns: f64,
        /// Depth change (m, + down).
        #[serde(default)]
        rise: f64,
        /// Where the vehicle points.
        #[serde(default)]
        heading: CircleHeading,
        /// Seconds.
        duration: f64,
    },
    /// Hold the pose with a smooth oscillation added: amplitude `amplitude` (per DOF), period
    /// `period` (s), tapered in and out by sin²(πu) so that the ends are at rest.
    Sway {
        /// Amplitude per DOF (m, rad).
        amplitude: [f64; 6],
        /// Oscillation period (s).
        period: f64,
        /// Seconds.
        duration: f64,
    },
}

/// Where a vehicle on a [`Segment::Circle`] points.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum CircleHeading {
    /// Along the path (surge along the circle; the shape of UUV Simulator's helix tutorials).
    #[default]
    Along,
    /// At the centre (sway along the circle: an inspection orbit around a monopile).
    Inward,
}

impl Segment {
    /// How long the segment lasts (s).
    pub fn duration(&self) -> f64 {
        match self {
            Self::Hold { duration }
            | Self::Move { duration, .. }
            | Self::Sway { duration, .. }
            | Self::Circle { duration, .. } => *duration,
        }
    }
}

/// The circle of a [`Segment::Circle`] started at `from`: its centre (x, y), the bearing of the
/// vehicle seen from the centre at the start, the total angle, the rise and the heading offset.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Arc {
    centre: [f64; 2],
    radius: f64,
    bearing0: f64,
    angle: f64,
    rise: f64,
}

impl Arc {
    fn new(from: &Vector6, radius: f64, turns: f64, rise: f64, heading: CircleHeading) -> Self {
        let psi = from[5];
        let angle = 2.0 * std::f64::consts::PI * turns;
        let (sp, cp) = psi.sin_cos();
        let (centre, bearing0) = match heading {
            CircleHeading::Along => {
                // Centre abeam on the side of the turn: starboard (−sin ψ, cos ψ) for ψ increasing.
                let side = turns.signum();
                (
                    [from[0] - side * radius * sp, from[1] + side * radius * cp],
                    psi - side * std::f64::consts::FRAC_PI_2,
                )
            }
            CircleHeading::Inward => (
                [from[0] + radius * cp, from[1] + radius * sp],
                psi + std::f64::consts::PI,
            ),
        };
        Self {
            centre,
            radius,
            bearing0,
            angle,
            rise,
        }
    }

    /// Pose and its time derivative at angle fraction s with ṡ = ds.
    fn at(&self, from: &Vector6, s: f64, ds: f64) -> (Vector6, Vector6) {
        let b = self.bearing0 + self.angle * s;
        let (sb, cb) = b.sin_cos();
        let db = self.angle * ds;
        let mut pose = *from;
        pose[0] = self.centre[0] + self.radius * cb;
        pose[1] = self.centre[1] + self.radius * sb;
        pose[2] = from[2] + self.rise * s;
        pose[5] = from[5] + self.angle * s;
        let mut rate = Vector6::zeros();
        rate[0] = -self.radius * sb * db;
        rate[1] = self.radius * cb * db;
        rate[2] = self.rise * ds;
        rate[5] = db;
        (pose, rate)
    }
}

/// The reference path of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSpec {
    /// The pose at t = 0 (m, rad).
    pub start: [f64; 6],
    /// The segments, in order.
    pub segments: Vec<Segment>,
}

impl PathSpec {
    /// The intervals `(from, to)` in seconds over which the path holds still (its
    /// [`Segment::Hold`]s), in order: where η̇_r = 0, so a noise-free run's error keeps falling.
    #[must_use]
    pub fn holds(&self) -> Vec<(f64, f64)> {
        let mut t = 0.0;
        let mut out = Vec::new();
        for seg in &self.segments {
            let d = seg.duration();
            if matches!(seg, Segment::Hold { .. }) {
                out.push((t, t + d));
            }
            t += d;
        }
        out
    }
}

impl PathSpec {
    /// Checks the path by its own rules: at least one segment; a finite start; every duration
    /// finite and > 0; every target finite and away from the Euler singularity (|θ| <
    /// [`MAX_PITCH`]); a finite circle of radius > 0 and non-zero turns; a finite sway whose
    /// period is > 0 and, given the controller's period `h`, at least 4h (to be tracked).
    /// [`Reference::new`] applies it without `h`; a scenario with its controller's period.
    ///
    /// # Errors
    /// The first rule broken: the field (`segments[2].duration`) and the value.
    pub fn validate(&self, h: Option<f64>) -> Result<(), PathError> {
        check_path(self, h).map_err(|(field, problem)| PathError { field, problem })
    }
}

/// A path that breaks a rule of [`PathSpec::validate`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {problem}")]
#[non_exhaustive]
pub struct PathError {
    /// The field, relative to the path (`start`, `segments[2].duration`).
    pub field: String,
    /// What is wrong, with the value.
    pub problem: String,
}

/// Pitch beyond which a pose is refused (rad): the Euler kinematics are singular at ±90°.
pub const MAX_PITCH: f64 = 1.4;

fn check_path(path: &PathSpec, h: Option<f64>) -> Result<(), (String, String)> {
    let invalid = |field: &str, problem: String| (field.to_owned(), problem);
    if path.segments.is_empty() {
        return Err(invalid("segments", "at least one segment is needed".into()));
    }
    if path.start.iter().any(|x| !x.is_finite()) {
        return Err(invalid(
            "start",
            format!("non-finite entry in {:?}", path.start),
        ));
    }
    for (i, seg) in path.segments.iter().enumerate() {
        let d = seg.duration();
        if !(d.is_finite() && d > 0.0) {
            return Err(invalid(
                &format!("segments[{i}].duration"),
                format!("must be finite and > 0, got {d}"),
            ));
        }
        check_segment(i, seg, h)?;
    }
    Ok(())
}

/// Segment `i`'s own fields (its duration is checked by [`check_path`]): a finite target away
/// from the Euler singularity, a sway period of at least 4h, a finite circle.
fn check_segment(i: usize, seg: &Segment, h: Option<f64>) -> Result<(), (String, String)> {
    let invalid = |field: &str, problem: String| (field.to_owned(), problem);
    match seg {
        Segment::Move { to, .. } if to.iter().any(|x| !x.is_finite()) => {
            return Err(invalid(
                &format!("segments[{i}].to"),
                format!("non-finite entry in {to:?}"),
            ));
        }
        Segment::Move { to, .. } if to[4].abs() >= MAX_PITCH => {
            return Err(invalid(
                &format!("segments[{i}].to"),
                format!(
                    "pitch θ = {} rad is too close to ±90° (Euler singularity); keep |θ| < {MAX_PITCH}",
                    to[4]
                ),
            ));
        }
        Segment::Sway {
            period, amplitude, ..
        } => {
            if !(period.is_finite() && *period > 0.0) {
                return Err(invalid(
                    &format!("segments[{i}].period"),
                    format!("must be finite and > 0, got {period}"),
                ));
            }
            if let Some(h) = h.filter(|h| *period < 4.0 * h) {
                return Err(invalid(
                    &format!("segments[{i}].period"),
                    format!(
                        "must be ≥ 4h = {} s to be tracked by a controller sampled at h = {h}, got {period}",
                        4.0 * h
                    ),
                ));
            }
            if amplitude.iter().any(|x| !x.is_finite()) {
                return Err(invalid(
                    &format!("segments[{i}].amplitude"),
                    "non-finite entry".into(),
                ));
            }
        }
        Segment::Circle {
            radius,
            turns,
            rise,
            ..
        } => {
            for (name, v, ok) in [
                ("radius", *radius, radius.is_finite() && *radius > 0.0),
                ("turns", *turns, turns.is_finite() && *turns != 0.0),
                ("rise", *rise, rise.is_finite()),
            ] {
                if !ok {
                    return Err(invalid(
                        &format!("segments[{i}].{name}"),
                        format!(
                            "must be finite{}, got {v}",
                            match name {
                                "radius" => " and > 0",
                                "turns" => " and non-zero",
                                _ => "",
                            }
                        ),
                    ));
                }
            }
        }
        _ => {}
    }
    Ok(())
}

#[derive(Clone, Debug, PartialEq)]
struct Piece {
    t0: f64,
    duration: f64,
    from: Vector6,
    kind: PieceKind,
}

#[derive(Clone, Debug, PartialEq)]
enum PieceKind {
    Hold,
    Move(Vector6),
    Sway { amplitude: Vector6, period: f64 },
    Circle(Arc),
}

/// The reference η_r(t), η̇_r(t) of a [`PathSpec`]; after the last segment the final pose is held.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    pieces: Vec<Piece>,
    end: Vector6,
    duration: f64,
}

impl Reference {
    /// Builds the reference of a path that keeps the rules of [`PathSpec::validate`].
    ///
    /// # Errors
    /// The first rule the path breaks (an empty path, a negative, zero or non-finite duration,
    /// a non-finite target, …), with its field and value.
    pub fn new(path: &PathSpec) -> Result<Self, PathError> {
        path.validate(None)?;
        let mut t = 0.0;
        let mut pose = Vector6::from(path.start);
        let mut pieces = Vec::with_capacity(path.segments.len());
        for seg in &path.segments {
            let (kind, next) = match seg {
                Segment::Hold { .. } => (PieceKind::Hold, pose),
                Segment::Move { to, .. } => {
                    (PieceKind::Move(Vector6::from(*to)), Vector6::from(*to))
                }
                Segment::Sway {
                    amplitude, period, ..
                } => (
                    PieceKind::Sway {
                        amplitude: Vector6::from(*amplitude),
                        period: *period,
                    },
                    pose,
                ),
                Segment::Circle {
                    radius,
                    turns,
                    rise,
                    heading,
                    ..
                } => {
                    let arc = Arc::new(&pose, *radius, *turns, *rise, *heading);
                    (PieceKind::Circle(arc), arc.at(&pose, 1.0, 0.0).0)
                }
            };
            pieces.push(Piece {
                t0: t,
                duration: seg.duration(),
                from: pose,
                kind,
            });
            t += seg.duration();
            pose = next;
        }
        Ok(Self {
            pieces,
            end: pose,
            duration: t,
        })
    }

    /// The length of the path (s).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// η_r(t) and η̇_r(t).
    pub fn at(&self, t: f64) -> ReferencePoint {
        let piece = self.pieces.iter().rev().find(|p| t >= p.t0);
        let Some(p) = piece.filter(|p| t < p.t0 + p.duration) else {
            let pose = if t < 0.0 {
                self.pieces.first().map_or(self.end, |p| p.from)
            } else {
                self.end
            };
            return ReferencePoint {
                eta: Eta::from_vector(pose),
                eta_dot: Vector6::zeros(),
            };
        };
        let u = (t - p.t0) / p.duration;
        match &p.kind {
            PieceKind::Hold => ReferencePoint {
                eta: Eta::from_vector(p.from),
                eta_dot: Vector6::zeros(),
            },
            PieceKind::Move(to) => {
                let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
                let ds = 30.0 * u * u * (1.0 - u) * (1.0 - u) / p.duration;
                ReferencePoint {
                    eta: Eta::from_vector(p.from + (to - p.from) * s),
                    eta_dot: (to - p.from) * ds,
                }
            }
            PieceKind::Circle(arc) => {
                let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
                let ds = 30.0 * u * u * (1.0 - u) * (1.0 - u) / p.duration;
                let (pose, rate) = arc.at(&p.from, s, ds);
                ReferencePoint {
                    eta: Eta::from_vector(pose),
                    eta_dot: rate,
                }
            }
            PieceKind::Sway { amplitude, period } => {
                let tau = t - p.t0;
                let w = 2.0 * std::f64::consts::PI / period;
                let taper = (std::f64::consts::PI * u).sin().powi(2);
                let dtaper =
                    std::f64::consts::PI / p.duration * (2.0 * std::f64::consts::PI * u).sin();
                let (sw, cw) = (w * tau).sin_cos();
                ReferencePoint {
                    eta: Eta::from_vector(p.from + amplitude * (taper * sw)),
                    eta_dot: amplitude * (dtaper * sw + taper * w * cw),
                }
            }
        }
    }

    /// |η̇_r(t)| of the linear part: whether the reference is moving.
    pub fn speed(&self, t: f64) -> f64 {
        self.at(t).eta_dot.fixed_rows::<3>(0).norm()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(feature = "scenario")]
    fn the_reference_velocity_is_the_derivative_of_the_position_and_is_continuous() {
        let s = crate::Scenario::paper().unwrap_or_else(|e| panic!("{e}"));
        let r = s.reference();
        let dt = 1e-5;
        let mut t = 0.013;
        let mut prev = r.at(0.0).eta_dot;
        while t < r.duration() {
            let fd = (r.at(t + dt).eta.as_vector() - r.at(t - dt).eta.as_vector()) / (2.0 * dt);
            let an = r.at(t).eta_dot;
            assert!((fd - an).amax() < 1e-6, "t = {t}: {fd} vs {an}");
            // C¹ (and C², by construction): no jump in velocity between 0.05 s samples.
            assert!((an - prev).amax() < 0.05, "velocity jump at {t}");
            prev = an;
            t += 0.05;
        }
    }

    fn circle_path(turns: f64, heading: CircleHeading) -> Reference {
        Reference::new(&PathSpec {
            start: [1.0, -2.0, 3.0, 0.0, 0.0, 0.7],
            segments: vec![
                Segment::Hold { duration: 2.0 },
                Segment::Circle {
                    radius: 2.0,
                    turns,
                    rise: 4.0,
                    heading,
                    duration: 60.0,
                },
                Segment::Hold { duration: 2.0 },
            ],
        })
        .expect("a valid path")
    }

    /// Every path rule refuses its broken path with the field and the value, before anything
    /// flies (an empty path once "completed" with 0 records; a negative duration was shortened).
    #[test]
    fn a_broken_path_is_refused_when_its_reference_is_built() {
        let hold = |d: f64| Segment::Hold { duration: d };
        let path = |segments: Vec<Segment>| PathSpec {
            start: [0.0; 6],
            segments,
        };
        let cases: Vec<(PathSpec, &str, &str)> = vec![
            (path(vec![]), "segments", "at least one"),
            (path(vec![hold(-1.0)]), "segments[0].duration", "-1"),
            (
                path(vec![hold(2.0), hold(0.0)]),
                "segments[1].duration",
                "> 0",
            ),
            (
                path(vec![hold(f64::INFINITY)]),
                "segments[0].duration",
                "inf",
            ),
            (
                PathSpec {
                    start: [0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0],
                    segments: vec![hold(1.0)],
                },
                "start",
                "NaN",
            ),
            (
                path(vec![Segment::Move {
                    to: [1.0, 0.0, f64::NAN, 0.0, 0.0, 0.0],
                    duration: 5.0,
                }]),
                "segments[0].to",
                "NaN",
            ),
            (
                path(vec![Segment::Move {
                    to: [0.0, 0.0, 0.0, 0.0, 1.5, 0.0],
                    duration: 5.0,
                }]),
                "segments[0].to",
                "1.5",
            ),
            (
                path(vec![Segment::Sway {
                    amplitude: [0.1; 6],
                    period: -2.0,
                    duration: 5.0,
                }]),
                "segments[0].period",
                "-2",
            ),
            (
                path(vec![Segment::Circle {
                    radius: 0.0,
                    turns: 1.0,
                    rise: 0.0,
                    heading: CircleHeading::Along,
                    duration: 5.0,
                }]),
                "segments[0].radius",
                "0",
            ),
        ];
        for (spec, field, value) in cases {
            let e = Reference::new(&spec).expect_err(field);
            assert_eq!(e.field, field, "{e}");
            assert!(e.problem.contains(value), "{field}: {e}");
        }
        // The sway rule that needs the controller's period: refused at h = 1 s, not without h.
        let sway = path(vec![Segment::Sway {
            amplitude: [0.1; 6],
            period: 2.0,
            duration: 5.0,
        }]);
        assert!(Reference::new(&sway).is_ok());
        let e = sway.validate(Some(1.0)).expect_err("period < 4h");
        assert!(e.problem.contains("4h = 4 s"), "{e}");
    }

    #[test]
    fn holds_are_where_the_reference_stands_still() {
        let spec = PathSpec {
            start: [0.0; 6],
            segments: vec![
                Segment::Hold { duration: 2.0 },
                Segment::Circle {
                    radius: 2.0,
                    turns: 1.0,
                    rise: 0.0,
                    heading: CircleHeading::Along,
                    duration: 10.0,
                },
                Segment::Hold { duration: 3.0 },
            ],
        };
        assert_eq!(spec.holds(), vec![(0.0, 2.0), (12.0, 15.0)]);
        let r = Reference::new(&spec).expect("a valid path");
        for (from, to) in spec.holds() {
            for k in 1..10 {
                let t = from + (to - from) * f64::from(k) / 10.0;
                assert_eq!(r.at(t).eta_dot.amax(), 0.0, "t = {t}");
            }
        }
        // Between the holds the reference moves.
        assert!(r.at(7.0).eta_dot.amax() > 0.1);
    }

    #[test]
    fn a_helix_keeps_its_radius_points_along_the_path_and_ends_where_it_began() {
        for turns in [2.0, -1.5] {
            let r = circle_path(turns, CircleHeading::Along);
            let start = r.at(0.0).eta;
            // The centre, from the first pose: abeam on the side of the turn.
            let psi0 = start.as_vector()[5];
            let side = f64::signum(turns);
            let c = [
                start.as_vector()[0] - side * 2.0 * psi0.sin(),
                start.as_vector()[1] + side * 2.0 * psi0.cos(),
            ];
            let mut t = 2.05;
            while t < 62.0 {
                let p = r.at(t);
                let e = p.eta.as_vector();
                let radius = ((e[0] - c[0]).powi(2) + (e[1] - c[1]).powi(2)).sqrt();
                assert!((radius - 2.0).abs() < 1e-12, "t = {t}: r = {radius}");
                // Velocity along the heading (surge only).
                let v = p.eta_dot;
                let speed = v[0].hypot(v[1]);
                if speed > 1e-6 {
                    let along = (v[0] * e[5].cos() + v[1] * e[5].sin()) / speed;
                    assert!((along - 1.0).abs() < 1e-9, "t = {t}: {along}");
                }
                // Derivative by central differences.
                let dt = 1e-5;
                let fd = (r.at(t + dt).eta.as_vector() - r.at(t - dt).eta.as_vector()) / (2.0 * dt);
                assert!((fd - v).amax() < 1e-6, "t = {t}: {fd} vs {v}");
                t += 0.37;
            }
            let end = r.at(70.0).eta;
            let d = end.as_vector() - start.as_vector();
            let full = turns.fract() == 0.0;
            if full {
                assert!(d[0].abs() < 1e-9 && d[1].abs() < 1e-9, "{d}");
            }
            assert!((d[2] - 4.0).abs() < 1e-12);
            assert!((d[5] - 2.0 * std::f64::consts::PI * turns).abs() < 1e-12);
            assert_eq!(r.at(70.0).eta_dot, Vector6::zeros());
        }
    }

    #[test]
    fn an_inward_orbit_faces_its_centre() {
        let r = circle_path(1.0, CircleHeading::Inward);
        let start = *r.at(0.0).eta.as_vector();
        let c = [
            start[0] + 2.0 * start[5].cos(),
            start[1] + 2.0 * start[5].sin(),
        ];
        for k in 0..50 {
            let t = 2.0 + 1.2 * f64::from(k);
            let e = *r.at(t).eta.as_vector();
            let to_centre = [(c[0] - e[0]) / 2.0, (c[1] - e[1]) / 2.0];
            assert!((to_centre[0] - e[5].cos()).abs() < 1e-12, "t = {t}");
            assert!((to_centre[1] - e[5].sin()).abs() < 1e-12, "t = {t}");
        }
    }
}
