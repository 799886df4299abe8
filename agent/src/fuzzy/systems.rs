//! The five systems of SPEC §5.2-5.3, generated from their principles, and
//! the direction terms (classes, ring, supports).
//!
//! The shipped files `agent/fis/fis1.fis`..`fis5.fis` are exactly
//! [`generate`]'s output written by [`Fis::to_fis_string`]; a test checks it
//! (regenerate with `peg fis export agent/fis` or
//! `PEG_REGENERATE_FIS=1 cargo test -p peg-agent --test fis_systems`).

use super::fis::{Fis, Rule, Term, Variable};
use super::mf::Mf;

/// The 17 direction terms in file order (thesis Table 5): `HW`, then the
/// ring from `LSW` (-157.5°) counter-clockwise to `RSW` (157.5°), then `HW1`.
/// SPEC §5.2.
pub const DIRECTION_TERMS: [&str; 17] = [
    "HW", "LSW", "SW", "RSS", "HS", "LSS", "SE", "RSE", "HE", "LSE", "NE", "RSN", "HN", "LSN",
    "NW", "RSW", "HW1",
];

/// The 16 distinct headings, counter-clockwise from east in 22.5° steps
/// (SPEC §5.2's ring; `HW1` is `HW`).
pub const RING: [&str; 16] = [
    "HE", "LSE", "NE", "RSN", "HN", "LSN", "NW", "RSW", "HW", "LSW", "SW", "RSS", "HS", "LSS",
    "SE", "RSE",
];

/// The 8 main classes (octants), counter-clockwise from east.
pub const OCTANTS: [&str; 8] = ["HE", "NE", "HN", "NW", "HW", "SW", "HS", "SE"];

/// Number of direction terms.
pub const N_DIRECTIONS: usize = 17;

/// Peak angle of direction term `t` (degrees; `HW` 180, `HW1` -180).
pub fn direction_peak(t: usize) -> f64 {
    match t {
        0 => 180.0,
        16 => -180.0,
        _ => -180.0 + 22.5 * t as f64,
    }
}

/// Position of direction term `t` on the 16-heading ring (0 = HE, CCW).
pub fn ring_position(t: usize) -> usize {
    match t {
        0 | 16 => 8,
        _ => (t + 8) % 16,
    }
}

/// The direction term whose peak is `angle` (a multiple of 22.5 in
/// `[-180, 180]`; 180 gives `HW`, -180 gives `HW1`).
fn term_at(angle: f64) -> usize {
    if angle >= 180.0 {
        0
    } else if angle <= -180.0 {
        16
    } else {
        ((angle + 180.0) / 22.5).round() as usize
    }
}

/// `trimf` of direction term `t`: 45° wide for the main classes, 15° for the
/// boundary classes (SPEC §5.2). `HW` and `HW1` extend past ±180.
pub fn direction_mf(t: usize) -> [f64; 3] {
    let p = direction_peak(t);
    let h = if ring_position(t) % 2 == 0 { 22.5 } else { 7.5 };
    [p - h, p, p + h]
}

/// Ring distance (0..=8) between two direction terms.
pub fn ring_distance(a: usize, b: usize) -> usize {
    let d = (ring_position(a) + 16 - ring_position(b)) % 16;
    d.min(16 - d)
}

/// Wraps an angle into `(-180, 180]`.
pub fn wrap_degrees(a: f64) -> f64 {
    let r = a.rem_euclid(360.0);
    if r > 180.0 { r - 360.0 } else { r }
}

/// The class of an angle (SPEC §5.2): the direction term of highest
/// membership at `angle` (wrapped into `(-180, 180]` first); ties go to the
/// first term in file order. Returns an index into [`DIRECTION_TERMS`].
pub fn direction_class(angle: f64) -> usize {
    let a = wrap_degrees(angle);
    let mut best = (0, f64::NEG_INFINITY);
    for t in 0..N_DIRECTIONS {
        let m = Mf::Trimf(direction_mf(t)).eval(a);
        if m > best.1 {
            best = (t, m);
        }
    }
    best.0
}

/// Support `(lo, hi)` of direction term `t` (where its membership is
/// non-zero; `HW`'s is `(157.5, 202.5)`).
pub fn direction_support(t: usize) -> (f64, f64) {
    let [a, _, c] = direction_mf(t);
    (a, c)
}

/// "A random value in the class" (SPEC §5.2): `u` in `[0, 1)` (the
/// caller's random draw) mapped uniformly onto the support of term `t`,
/// wrapped into `(-180, 180]`.
pub fn sample_in_direction(t: usize, u: f64) -> f64 {
    let (lo, hi) = direction_support(t);
    wrap_degrees(lo + u * (hi - lo))
}

/// The octant (index into [`OCTANTS`]) of an angle: the nearest main
/// heading, 45° sectors centred on E, NE, N, ... (ties counter-clockwise).
pub fn octant(angle: f64) -> usize {
    let a = wrap_degrees(angle).rem_euclid(360.0);
    ((a / 45.0 + 0.5).floor() as usize) % 8
}

/// The term reached from target term `target` by `k` ring steps away from
/// the obstacle/pursuer term `from`: counter-clockwise when it is exactly
/// ahead (same heading), otherwise away from it (SPEC §5.3).
pub fn rotate_away(target: usize, from: usize, k: usize) -> usize {
    if k == 0 {
        return target;
    }
    let delta = (ring_position(from) + 16 - ring_position(target)) % 16;
    // `from` counter-clockwise of the target (1..=7): turn clockwise.
    let sign = if (1..=7).contains(&delta) { -1.0 } else { 1.0 };
    let a = direction_peak(target) + sign * 22.5 * k as f64;
    let a = if a > 180.0 {
        a - 360.0
    } else if a < -180.0 {
        a + 360.0
    } else {
        a
    };
    term_at(a)
}

/// The opposite heading of term `t` (FIS5): HE → HW1, HW/HW1 → HE.
pub fn opposite(t: usize) -> usize {
    let p = direction_peak(t);
    term_at(if p >= 0.0 { p - 180.0 } else { p + 180.0 })
}

fn trap(name: &str, p: [f64; 4]) -> Term {
    Term::new(name, Mf::Trapmf(p))
}

fn tri(name: &str, p: [f64; 3]) -> Term {
    Term::new(name, Mf::Trimf(p))
}

fn var(name: &str, range: [f64; 2], terms: Vec<Term>) -> Variable {
    Variable {
        name: name.into(),
        range,
        terms,
    }
}

/// armour, camouflage, lethality, penetrability (SPEC §5.2). Shoulders are
/// written beyond the range (`[0 0 3 4]` as `[-1 0 3 4]`).
fn attribute(name: &str) -> Variable {
    var(
        name,
        [0.0, 10.0],
        vec![
            trap("low", [-1.0, 0.0, 3.0, 4.0]),
            trap("medium", [3.0, 4.0, 6.0, 7.0]),
            trap("high", [6.0, 7.0, 10.0, 11.0]),
        ],
    )
}

fn trafficability() -> Variable {
    var(
        "trafficability",
        [0.0, 10.0],
        vec![
            trap("low", [-1.0, 0.0, 3.0, 5.0]),
            trap("medium", [3.0, 4.5, 5.5, 7.0]),
            trap("high", [5.0, 7.0, 10.0, 11.0]),
        ],
    )
}

fn clutter() -> Variable {
    var(
        "clutter",
        [0.0, 1.0],
        vec![
            trap("low", [-0.1, 0.0, 0.075, 0.15]),
            trap("medium", [0.075, 0.15, 0.375, 0.4375]),
            trap("high", [0.375, 0.4375, 1.0, 1.1]),
        ],
    )
}

fn altitude(name: &str) -> Variable {
    var(
        name,
        [-100.0, 100.0],
        vec![
            trap("lower", [-120.0, -100.0, -40.0, 0.0]),
            tri("same", [-40.0, 0.0, 40.0]),
            trap("higher", [0.0, 40.0, 100.0, 120.0]),
        ],
    )
}

fn distance(name: &str, labels: [&str; 3]) -> Variable {
    var(
        name,
        [0.0, 7.0],
        vec![
            trap(labels[0], [-1.0, 0.0, 2.0, 3.0]),
            trap(labels[1], [2.0, 2.5, 4.0, 4.5]),
            trap(labels[2], [4.0, 4.5, 7.0, 8.0]),
        ],
    )
}

fn level(name: &str) -> Variable {
    var(
        name,
        [0.0, 10.0],
        vec![
            trap("low", [-1.0, 0.0, 3.0, 5.0]),
            tri("medium", [3.0, 5.0, 7.0]),
            trap("high", [5.0, 7.0, 10.0, 11.0]),
        ],
    )
}

/// A direction variable with the 17 triangles (SPEC §5.2).
pub fn direction(name: &str) -> Variable {
    var(
        name,
        [-180.0, 180.0],
        (0..N_DIRECTIONS)
            .map(|t| tri(DIRECTION_TERMS[t], direction_mf(t)))
            .collect(),
    )
}

fn separation() -> Variable {
    distance("separation", ["small", "large", "very_large"])
}

fn system(name: &str, inputs: Vec<Variable>, outputs: Vec<Variable>) -> Fis {
    let mut f = Fis::new(name);
    f.inputs = inputs;
    f.outputs = outputs;
    f
}

fn rule(ante: &[usize], cons: &[usize]) -> Rule {
    Rule {
        antecedents: ante.iter().map(|&i| i as i32 + 1).collect(),
        consequents: cons.iter().map(|&i| i as i32 + 1).collect(),
        weight: 1.0,
        connective: super::fis::Connective::And,
    }
}

/// FIS1 (SPEC §5.3): camouflage, obstacle altitude, trafficability, target
/// direction → climb, time-delay-region, goal-steer; 459 rules.
pub fn generate_fis1() -> Fis {
    let mut f = system(
        "fis1",
        vec![
            attribute("camouflage"),
            altitude("obstacle_altitude"),
            trafficability(),
            direction("target_direction"),
        ],
        vec![
            altitude("climb"),
            level("time_delay_region"),
            direction("goal_steer"),
        ],
    );
    for c in 0..3 {
        for alt in 0..3 {
            for tr in 0..3 {
                for t in 0..N_DIRECTIONS {
                    let climb = (c as i32 - i32::from(alt == 2)).clamp(0, 2) as usize;
                    f.rules.push(rule(&[c, alt, tr, t], &[climb, 2 - tr, t]));
                }
            }
        }
    }
    f
}

/// FIS2's danger index `s = L + (2 - P) - A` and its outputs
/// (separation, delay, trap) for distance index `d` (SPEC §5.3).
pub fn fis2_consequents(armour: usize, dist: usize, pen: usize, leth: usize) -> [usize; 3] {
    let s = leth as i32 + (2 - pen as i32) - armour as i32;
    let sep = if s <= 0 {
        0
    } else if s <= 2 {
        1
    } else {
        2
    };
    let delay = match dist {
        0 if s >= 1 => 2,
        1 if s >= 2 => 1,
        _ => 0,
    };
    let trap = if dist == 0 && s >= 3 {
        2
    } else if (dist == 0 && s >= 1) || (dist == 1 && s >= 3) {
        1
    } else {
        0
    };
    [sep, delay, trap]
}

/// FIS2 (SPEC §5.3): armour, obstacle distance, penetrability, lethality →
/// separation, time-delay-obstacle, probability-trap; 81 rules.
pub fn generate_fis2() -> Fis {
    let mut f = system(
        "fis2",
        vec![
            attribute("armour"),
            distance("obstacle_distance", ["near", "far", "very_far"]),
            attribute("penetrability"),
            attribute("lethality"),
        ],
        vec![
            separation(),
            level("time_delay_obstacle"),
            level("probability_trap"),
        ],
    );
    for a in 0..3 {
        for d in 0..3 {
            for p in 0..3 {
                for l in 0..3 {
                    f.rules
                        .push(rule(&[a, d, p, l], &fis2_consequents(a, d, p, l)));
                }
            }
        }
    }
    f
}

/// FIS3 (SPEC §5.3): obstacle direction, obstacle distance, clutter, target
/// direction → separation, probability-trap, goal-steer; 2601 rules.
pub fn generate_fis3() -> Fis {
    let mut f = system(
        "fis3",
        vec![
            direction("obstacle_direction"),
            distance("obstacle_distance", ["near", "far", "very_far"]),
            clutter(),
            direction("target_direction"),
        ],
        vec![
            separation(),
            level("probability_trap"),
            direction("goal_steer"),
        ],
    );
    for o in 0..N_DIRECTIONS {
        for d in 0..3 {
            for c in 0..3 {
                for t in 0..N_DIRECTIONS {
                    let k = match ring_distance(o, t) {
                        0 => usize::from(d < 2),
                        1 => usize::from(d == 0),
                        _ => 0,
                    };
                    let base: usize = 2 - d;
                    let sep = if c == 2 { base.saturating_sub(1) } else { base };
                    let trap = if d == 0 && c == 2 {
                        2
                    } else if (d == 0 && c == 1) || (d == 1 && c == 2) {
                        1
                    } else {
                        0
                    };
                    f.rules
                        .push(rule(&[o, d, c, t], &[sep, trap, rotate_away(t, o, k)]));
                }
            }
        }
    }
    f
}

/// FIS4 (SPEC §5.3): pursuer direction, target direction, camouflage →
/// goal-steer; 867 rules, `k = max(0, 3 - d - c)`.
pub fn generate_fis4() -> Fis {
    let mut f = system(
        "fis4",
        vec![
            direction("pursuer_direction"),
            direction("target_direction"),
            attribute("camouflage"),
        ],
        vec![direction("goal_steer")],
    );
    for p in 0..N_DIRECTIONS {
        for t in 0..N_DIRECTIONS {
            for c in 0..3 {
                let k = 3usize.saturating_sub(ring_distance(p, t) + c);
                f.rules.push(rule(&[p, t, c], &[rotate_away(t, p, k)]));
            }
        }
    }
    f
}

/// FIS5 (SPEC §5.3): pursuer direction → goal-steer, the opposite heading;
/// 17 rules.
pub fn generate_fis5() -> Fis {
    let mut f = system(
        "fis5",
        vec![direction("pursuer_direction")],
        vec![direction("goal_steer")],
    );
    for p in 0..N_DIRECTIONS {
        f.rules.push(rule(&[p], &[opposite(p)]));
    }
    f
}

/// System `n` (1..=5) from the generator.
///
/// # Panics
/// If `n` is not in 1..=5.
pub fn generate(n: usize) -> Fis {
    match n {
        1 => generate_fis1(),
        2 => generate_fis2(),
        3 => generate_fis3(),
        4 => generate_fis4(),
        5 => generate_fis5(),
        _ => panic!("there are five systems, not {n}"),
    }
}

/// The shipped `.fis` text of system `n` (1..=5), carried in the binary.
///
/// # Panics
/// If `n` is not in 1..=5.
pub fn shipped_text(n: usize) -> &'static str {
    match n {
        1 => include_str!("../../fis/fis1.fis"),
        2 => include_str!("../../fis/fis2.fis"),
        3 => include_str!("../../fis/fis3.fis"),
        4 => include_str!("../../fis/fis4.fis"),
        5 => include_str!("../../fis/fis5.fis"),
        _ => panic!("there are five systems, not {n}"),
    }
}

/// The shipped system `n` (1..=5), parsed.
///
/// # Panics
/// If `n` is not in 1..=5 (the shipped files are checked by the tests).
pub fn shipped(n: usize) -> Fis {
    super::parse_fis(shipped_text(n)).expect("shipped .fis files are valid (tested)")
}

/// Index of the circular output (`goal_steer`) of a system, if it has one.
pub fn goal_steer_output(fis: &Fis) -> Option<usize> {
    fis.output_index("goal_steer")
}
