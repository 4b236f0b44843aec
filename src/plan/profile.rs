//! Trapezoidal speed profiles and arc-length parametrised polylines: how the runtime times
//! every motion, and what the checker times its joint-speed checks with (one
//! parametrisation for both, so the check sees the speeds the run will ask for).

use nalgebra::Vector3;

/// A linear move's rotation counts as distance at this many metres per radian, so a pure
/// re-orientation takes time too (the runtime's `move linear` and `retreat`).
pub const ROTATION_LENGTH: f64 = 0.1;
/// A guarded approach (`contact`) reaches its speed in this time, s, and keeps it.
pub const APPROACH_RAMP: f64 = 0.1;

/// Distance `length` covered with speed ≤ `v`, acceleration ≤ `a`, starting and ending at
/// rest (a triangle when the path is too short to reach `v`).
#[derive(Clone, Copy, Debug)]
pub struct Profile {
    length: f64,
    /// The cruise speed asked for; `v` is the one reached (lower on a short way).
    asked: f64,
    v: f64,
    a: f64,
    t_acc: f64,
    t_total: f64,
}

impl Profile {
    pub fn new(length: f64, v: f64, a: f64) -> Self {
        let (v, a) = (v.max(1e-9), a.max(1e-9));
        let mut t_acc = v / a;
        let mut v_peak = v;
        if a * t_acc * t_acc > length {
            t_acc = (length / a).sqrt();
            v_peak = a * t_acc;
        }
        let cruise = if v_peak > 0.0 {
            (length - a * t_acc * t_acc) / v_peak
        } else {
            0.0
        };
        Profile {
            length,
            asked: v,
            v: v_peak,
            a,
            t_acc,
            t_total: 2.0 * t_acc + cruise.max(0.0),
        }
    }

    /// Standing still for `duration` s (a `hold`): distance, speed and acceleration 0.
    pub fn dwell(duration: f64) -> Self {
        Profile {
            length: 0.0,
            asked: 0.0,
            v: 0.0,
            a: 0.0,
            t_acc: 0.0,
            t_total: duration.max(0.0),
        }
    }

    pub fn duration(&self) -> f64 {
        self.t_total
    }

    /// The same distance and acceleration at another cruise speed.
    pub fn with_speed(&self, v: f64) -> Self {
        Profile::new(self.length, v, self.a)
    }

    /// The same speed and acceleration over another distance.
    pub fn with_length(&self, length: f64) -> Self {
        Profile::new(length, self.asked, self.a)
    }

    /// The same distance at another cruise speed and acceleration.
    pub fn with_pace(&self, v: f64, a: f64) -> Self {
        Profile::new(self.length, v, a)
    }

    /// The acceleration the profile is built with, m/s² (or rad/s²).
    pub fn accel(&self) -> f64 {
        self.a
    }

    /// The cruise speed asked for, m/s (or rad/s): reached only on a way long enough.
    pub fn asked_speed(&self) -> f64 {
        self.asked
    }

    /// Acceleration along the way when the distance `s` is covered: `a` while speeding up,
    /// 0 at cruise, `−a` while braking ([`Profile::at`] read by distance). At the switch
    /// points it takes the phase being entered.
    pub fn accel_at_distance(&self, s: f64) -> f64 {
        let ramp = 0.5 * self.a * self.t_acc * self.t_acc;
        if s < 0.0 || s > self.length || self.length <= 0.0 {
            0.0
        } else if s < ramp {
            self.a
        } else if s >= self.length - ramp {
            -self.a
        } else {
            0.0
        }
    }

    /// The distance the profile covers, m (or rad).
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Speed when the distance `s` is covered: `√(2as)` while accelerating, the cruise
    /// speed, `√(2a(L − s))` while braking ([`Profile::at`] read by distance, not time).
    pub fn speed_at_distance(&self, s: f64) -> f64 {
        let ramp = 0.5 * self.a * self.t_acc * self.t_acc;
        if s <= 0.0 || s >= self.length {
            0.0
        } else if s < ramp {
            (2.0 * self.a * s).sqrt().min(self.v)
        } else if s > self.length - ramp {
            (2.0 * self.a * (self.length - s)).sqrt().min(self.v)
        } else {
            self.v
        }
    }

    /// (distance, speed, acceleration) at time `t`.
    pub fn at(&self, t: f64) -> (f64, f64, f64) {
        let (a, v, ta, tt) = (self.a, self.v, self.t_acc, self.t_total);
        if t <= 0.0 {
            (0.0, 0.0, 0.0)
        } else if t < ta {
            (0.5 * a * t * t, a * t, a)
        } else if t < tt - ta {
            (0.5 * a * ta * ta + v * (t - ta), v, 0.0)
        } else if t < tt {
            let r = tt - t;
            (self.length - 0.5 * a * r * r, a * r, -a)
        } else {
            (self.length, 0.0, 0.0)
        }
    }
}

/// A polyline walked by arc length.
pub struct Polyline {
    points: Vec<Vector3<f64>>,
    cumulative: Vec<f64>,
}

impl Polyline {
    pub fn new(points: &[Vector3<f64>]) -> Self {
        let mut cumulative = vec![0.0];
        for w in points.windows(2) {
            let last = cumulative.last().copied().unwrap_or(0.0);
            cumulative.push(last + (w[1] - w[0]).norm());
        }
        Polyline {
            points: points.to_vec(),
            cumulative,
        }
    }

    pub fn length(&self) -> f64 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }

    /// The segment `i` (from point `i - 1` to point `i`) arc length `s` falls on, and how
    /// far along it (0 to 1); `(0, 0.0)` for a path of fewer than two points.
    pub fn locate(&self, s: f64) -> (usize, f64) {
        if self.points.len() < 2 {
            return (0, 0.0);
        }
        let s = s.clamp(0.0, self.length());
        let i = self
            .cumulative
            .partition_point(|c| *c <= s)
            .clamp(1, self.points.len() - 1);
        let seg = self.cumulative[i] - self.cumulative[i - 1];
        let t = if seg > 0.0 {
            (s - self.cumulative[i - 1]) / seg
        } else {
            1.0
        };
        (i, t.clamp(0.0, 1.0))
    }

    /// Point and unit tangent at arc length `s`.
    pub fn at(&self, s: f64) -> (Vector3<f64>, Vector3<f64>) {
        if self.points.len() < 2 {
            return (
                self.points.first().copied().unwrap_or_else(Vector3::zeros),
                Vector3::zeros(),
            );
        }
        let s = s.clamp(0.0, self.length());
        let i = self
            .cumulative
            .partition_point(|c| *c <= s)
            .clamp(1, self.points.len() - 1);
        let (a, b) = (self.points[i - 1], self.points[i]);
        let seg = self.cumulative[i] - self.cumulative[i - 1];
        let d = b - a;
        let tangent = if seg > 0.0 { d / seg } else { Vector3::zeros() };
        (a + tangent * (s - self.cumulative[i - 1]), tangent)
    }
}
