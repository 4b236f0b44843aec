//! Path geometry: worked examples, then properties over many parameters.

use super::*;
use proptest::prelude::*;

/// Force along the frame's z: patterns run in x and y.
const Z: ForceAxes = [false, false, true];

fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

fn pt(w: &[f64; 3]) -> Vector3<f64> {
    v(w[0], w[1], w[2])
}

fn close(a: Vector3<f64>, b: Vector3<f64>) -> bool {
    (a - b).norm() < 1e-9
}

fn chords(p: &PathPlan) -> Vec<f64> {
    p.waypoints.windows(2).map(|w| (pt(&w[1]) - pt(&w[0])).norm()).collect()
}

#[test]
fn a_line_runs_from_start_to_end() {
    let p = line(v(0.0, -0.3, 0.0), v(0.0, 0.3, 0.0)).unwrap();
    assert_eq!(p.pattern, PathPattern::Line);
    assert_eq!(p.waypoints, vec![[0.0, -0.3, 0.0], [0.0, 0.3, 0.0]]);
    assert!((p.length - 0.6).abs() < 1e-12);
}

#[test]
fn a_path_that_ends_where_it_starts_is_refused() {
    let s = v(0.1, 0.2, 0.0);
    assert_eq!(line(s, s), Err(PathError::ZeroLength));
    assert_eq!(zigzag(s, s, 0.02, 0.01, Z), Err(PathError::ZeroLength));
    assert_eq!(edge(Some(s), &[s]), Err(PathError::ZeroLength));
}

#[test]
fn zigzag_corners_alternate_half_a_width_either_side() {
    let p = zigzag(v(0.0, 0.0, 0.0), v(0.1, 0.0, 0.0), 0.02, 0.03, Z).unwrap();
    // Corners at 15, 45, 75 mm and the last one clipped to the end, 100 mm.
    let expected = [
        [0.0, 0.0, 0.0],
        [0.015, 0.01, 0.0],
        [0.045, -0.01, 0.0],
        [0.075, 0.01, 0.0],
        [0.1, -0.01, 0.0],
        [0.1, 0.0, 0.0],
    ];
    assert_eq!(p.waypoints.len(), expected.len());
    for (w, e) in p.waypoints.iter().zip(expected) {
        assert!(close(pt(w), pt(&e)), "{w:?} ≠ {e:?}");
    }
}

#[test]
fn a_spiral_reaches_its_radius_in_short_chords() {
    let p = spiral(v(0.0, 0.0, 0.0), 0.05, 0.01, Z).unwrap();
    let last = pt(p.waypoints.last().unwrap());
    assert!((last.norm() - 0.05).abs() < 1e-9);
    let c = chords(&p);
    // From the centre the first step is 5 rad at the 1 mm floor: 5·pitch/2π out.
    assert!((c[0] - 5.0 * 0.01 / (2.0 * PI)).abs() < 1e-9);
    assert!(c[1..].iter().all(|c| *c <= 1.07 * SPIRAL_CHORD), "{c:?}");
}

#[test]
fn a_raster_turns_at_the_same_end_and_steps_one_pitch() {
    let p = raster(v(0.0, 0.0, 0.0), [0.2, 0.1], 0.05, 0.0, Z).unwrap();
    let expected = [
        [0.0, 0.0, 0.0],
        [0.2, 0.0, 0.0],
        [0.2, 0.05, 0.0],
        [0.0, 0.05, 0.0],
        [0.0, 0.1, 0.0],
        [0.2, 0.1, 0.0],
    ];
    assert_eq!(p.waypoints, expected);
    assert!((p.length - 0.7).abs() < 1e-12);
}

#[test]
fn a_raster_turned_by_its_angle() {
    let p = raster(v(0.0, 0.0, 0.0), [0.2, 0.1], 0.1, PI / 2.0, Z).unwrap();
    // Lines along +y, stepping along −x.
    assert!(close(pt(&p.waypoints[1]), v(0.0, 0.2, 0.0)));
    assert!(close(pt(&p.waypoints[2]), v(-0.1, 0.2, 0.0)));
}

#[test]
fn pattern_parameters_must_be_positive() {
    let s = v(0.0, 0.0, 0.0);
    let size = Err(PathError::NonPositive { what: Param::Size });
    assert_eq!(raster(s, [0.0, 0.1], 0.01, 0.0, Z), size);
    assert_eq!(raster(s, [0.1, -0.1], 0.01, 0.0, Z), size);
    let pitch = Err(PathError::NonPositive { what: Param::Pitch });
    assert_eq!(spiral(s, 0.1, 0.0, Z), pitch);
    assert_eq!(spiral(s, 0.1, f64::NAN, Z), pitch);
    assert_eq!(zigzag(s, v(1.0, 0.0, 0.0), 0.01, -1.0, Z), pitch);
    assert_eq!(
        spiral(s, 0.0, 0.01, Z),
        Err(PathError::NonPositive { what: Param::Radius })
    );
}

#[test]
fn a_planar_pattern_needs_exactly_one_force_axis() {
    let s = v(0.0, 0.0, 0.0);
    assert_eq!(spiral(s, 0.1, 0.01, [false; 3]), Err(PathError::NotPlanar { axes: 3 }));
    assert_eq!(
        raster(s, [0.1, 0.1], 0.01, 0.0, [true, false, true]),
        Err(PathError::NotPlanar { axes: 1 })
    );
    assert_eq!(surface_plane([true, false, false]), Ok([1, 2]));
    // A line or an edge needs no plane.
    assert!(line(s, v(0.0, 0.1, 0.0)).is_ok());
}

#[test]
fn too_fine_a_pitch_is_refused_not_expanded() {
    let s = v(0.0, 0.0, 0.0);
    assert_eq!(
        zigzag(s, v(1.0, 0.0, 0.0), 0.01, 1e-6, Z),
        Err(PathError::TooManyWaypoints {
            n: 1_000_002,
            max: MAX_WAYPOINTS
        })
    );
    assert!(matches!(
        spiral(s, 1.0, 1e-4, Z),
        Err(PathError::TooManyWaypoints { n, max: MAX_WAYPOINTS }) if n == MAX_WAYPOINTS + 1
    ));
    // So many lines that counting them overflows: refused all the same.
    assert!(matches!(
        raster(s, [1e12, 1e12], 1e-15, 0.0, Z),
        Err(PathError::TooManyWaypoints { max: MAX_WAYPOINTS, .. })
    ));
}

#[test]
fn an_edge_starts_where_the_tool_is() {
    let points = [v(0.0, -0.1, 0.0), v(0.0, 0.1, 0.0)];
    let from_elsewhere = edge(Some(v(0.0, -0.2, 0.0)), &points).unwrap();
    assert_eq!(from_elsewhere.waypoints.len(), 3);
    assert!((from_elsewhere.length - 0.3).abs() < 1e-12);
    let from_first = edge(Some(v(0.0, -0.1, 0.0)), &points).unwrap();
    assert_eq!(from_first.waypoints.len(), 2);
    assert_eq!(edge(None, &points).unwrap().waypoints.len(), 2);
}

#[test]
fn the_start_lies_on_the_surface() {
    let s = on_surface(Some(v(0.1, 0.2, 0.3)), Z);
    assert_eq!(s, v(0.1, 0.2, 0.0));
    assert_eq!(on_surface(None, Z), Vector3::zeros());
}

// ------------------------------------------------------------ properties

fn force_axes() -> impl Strategy<Value = ForceAxes> {
    (0usize..3).prop_map(|k| {
        let mut f = [false; 3];
        f[k] = true;
        f
    })
}

/// A point in the surface plane of `force`, within a metre.
fn on_plane(force: ForceAxes, c: [f64; 3]) -> Vector3<f64> {
    on_surface(Some(v(c[0], c[1], c[2])), force)
}

fn coords() -> impl Strategy<Value = [f64; 3]> {
    [-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64]
}

/// Every expansion keeps within the cap (a zigzag's start and end come on top of its corners).
fn within_cap(p: &PathPlan) -> bool {
    p.waypoints.len() <= MAX_WAYPOINTS + 2
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn lines_start_and_end_where_asked(a in coords(), b in coords()) {
        let (s, e) = (v(a[0], a[1], a[2]), v(b[0], b[1], b[2]));
        match line(s, e) {
            Ok(p) => {
                prop_assert!(close(pt(&p.waypoints[0]), s));
                prop_assert!(close(pt(&p.waypoints[1]), e));
                prop_assert!((p.length - (e - s).norm()).abs() < 1e-9);
            }
            Err(err) => prop_assert!(err == PathError::ZeroLength && (e - s).norm() < 1e-6),
        }
    }

    #[test]
    fn zigzags_keep_their_corners_on_the_band(
        force in force_axes(), a in coords(), b in coords(),
        width in 1e-3..0.1f64, pitch in 1e-3..0.1f64,
    ) {
        let (s, e) = (on_plane(force, a), on_plane(force, b));
        let Ok(p) = zigzag(s, e, width, pitch, force) else { return Ok(()) };
        let len = (e - s).norm();
        let dir = (e - s) / len;
        let w = &p.waypoints;
        prop_assert!(within_cap(&p));
        prop_assert_eq!(w.len(), (len / pitch).ceil() as usize + 2);
        prop_assert!(close(pt(&w[0]), s));
        prop_assert!(close(pt(&w[w.len() - 1]), e));
        let mut last_along = 0.0;
        for (k, c) in w[1..w.len() - 1].iter().enumerate() {
            let d = pt(c) - s;
            let along = d.dot(&dir);
            let across = d - dir * along;
            // Half a width off the line, alternately to either side, in the surface plane.
            prop_assert!((across.norm() - width / 2.0).abs() < 1e-9);
            if k > 0 {
                let before = pt(&w[k]) - s;
                let before = before - dir * before.dot(&dir);
                prop_assert!(across.dot(&before) < 0.0);
            }
            prop_assert!(along >= last_along - 1e-9 && along <= len + 1e-9);
            last_along = along;
            for i in 0..3 {
                if force[i] { prop_assert!(c[i].abs() < 1e-9); }
            }
        }
        prop_assert!(p.length >= len - 1e-9);
    }

    #[test]
    fn spirals_reach_their_radius_in_bounded_chords(
        force in force_axes(), a in coords(), radius in 1e-3..0.3f64, pitch in 1e-3..0.1f64,
    ) {
        let s = on_plane(force, a);
        match spiral(s, radius, pitch, force) {
            Ok(p) => {
                prop_assert!(within_cap(&p));
                prop_assert!(close(pt(&p.waypoints[0]), s));
                let last = pt(&p.waypoints[p.waypoints.len() - 1]);
                prop_assert!(((last - s).norm() - radius).abs() < 1e-9);
                let c = chords(&p);
                // The first step leaves the centre 5 rad round at the 1 mm floor.
                prop_assert!((c[0] - (5.0 * pitch / (2.0 * PI)).min(radius)).abs() < 1e-9);
                prop_assert!(c[1..].iter().all(|c| *c <= 1.07 * SPIRAL_CHORD));
                prop_assert!(p.waypoints.iter().all(|w| (pt(w) - s).norm() <= radius + 1e-9));
                prop_assert!((p.length - c.iter().sum::<f64>()).abs() < 1e-9);
            }
            Err(err) => {
                let over_cap = matches!(err, PathError::TooManyWaypoints { n, max } if n > max);
                prop_assert!(over_cap, "unexpected {:?}", err);
            }
        }
    }

    #[test]
    fn rasters_run_full_lines_a_pitch_apart(
        force in force_axes(), a in coords(), l in 1e-3..1.0f64, w in 1e-3..1.0f64,
        pitch in 1e-3..0.2f64, angle in -PI..PI,
    ) {
        let s = on_plane(force, a);
        let Ok(p) = raster(s, [l, w], pitch, angle, force) else {
            return Ok(());
        };
        let lines = (w / pitch).floor() as usize + 1;
        prop_assert!(within_cap(&p));
        prop_assert_eq!(p.waypoints.len(), 2 * lines);
        prop_assert!(close(pt(&p.waypoints[0]), s));
        for (k, c) in chords(&p).iter().enumerate() {
            // Even chords run a line, odd ones turn at its end onto the next.
            let expected = if k % 2 == 0 { l } else { pitch };
            prop_assert!((c - expected).abs() < 1e-9, "chord {} is {} not {}", k, c, expected);
        }
        let expected = lines as f64 * l + (lines - 1) as f64 * pitch;
        prop_assert!((p.length - expected).abs() < 1e-9);
        // Every point lies within the patch (the plane axes turned by the angle).
        let [i, j] = surface_plane(force).unwrap();
        let u = axis(i) * angle.cos() + axis(j) * angle.sin();
        let n = axis(j) * angle.cos() - axis(i) * angle.sin();
        for c in &p.waypoints {
            let d = pt(c) - s;
            prop_assert!(d.dot(&u) > -1e-9 && d.dot(&u) < l + 1e-9);
            prop_assert!(d.dot(&n) > -1e-9 && d.dot(&n) < w + 1e-9);
        }
    }

    #[test]
    fn edges_pass_every_point_and_end_at_the_last(
        start in proptest::option::of(coords()), points in proptest::collection::vec(coords(), 1..8),
    ) {
        let start = start.map(|c| v(c[0], c[1], c[2]));
        let points: Vec<_> = points.iter().map(|c| v(c[0], c[1], c[2])).collect();
        let Ok(p) = edge(start, &points) else { return Ok(()) };
        let w = &p.waypoints;
        prop_assert!(close(pt(&w[w.len() - 1]), points[points.len() - 1]));
        if let Some(s) = start {
            prop_assert!(close(pt(&w[0]), s) || close(pt(&w[0]), points[0]));
        }
        prop_assert!((p.length - length(&w.iter().map(pt).collect::<Vec<_>>())).abs() < 1e-9);
    }

    #[test]
    fn the_cap_bounds_every_pattern(
        force in force_axes(), size in 1e-3..1e3f64, pitch in 1e-6..1e-2f64,
    ) {
        let s = Vector3::zeros();
        let e = on_plane(force, [size, size, size]);
        for result in [
            zigzag(s, e, 0.01, pitch, force),
            raster(s, [size, size], pitch, 0.0, force),
        ] {
            match result {
                Ok(p) => prop_assert!(within_cap(&p)),
                Err(PathError::TooManyWaypoints { n, max }) => prop_assert!(n > max),
                Err(other) => prop_assert!(false, "unexpected {:?}", other),
            }
        }
    }
}
