//! The immediate reward of `SPEC §7`, as pure functions of what the agent
//! knows. The agent scores its candidate moves; this module turns ranks
//! into reward terms and adds them up.
//!
//! - target term: the enterable neighbours ranked by distance to the final
//!   target ([`Better::Lower`]); for the pursuer, by angular distance
//!   between the move's bearing and the evader's direction
//!   ([`Better::Lower`], see [`angular_distance`]). Best +1, worst −1,
//!   linear by rank ([`rank_reward`]).
//! - violation term: −1 if the move violated a separation radius this
//!   step, else +1 ([`violation_term`]).
//! - pursuer term (evader with pursuer intel only): the neighbours ranked
//!   by angular distance from the pursuer's direction, farthest +1,
//!   nearest −1 ([`Better::Higher`]).
//!
//! `r = target + violation (+ pursuer)` ([`RewardTerms::total`]).

/// Scores closer than this are tied (the tolerance of `SPEC §6.4`).
pub const TIE_EPS: f64 = 1e-9;

/// One candidate move for the ranking: its action (0..7), its score, and
/// whether the agent could enter the cell. Only enterable candidates with a
/// finite score are ranked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub action: usize,
    pub score: f64,
    pub enterable: bool,
}

/// Which end of the scores is best.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Better {
    /// Smallest score best (distance to target, angle to the evader).
    Lower,
    /// Largest score best (angle away from the pursuer).
    Higher,
}

/// The rank term of `SPEC §7` for the `chosen` action: the ranked
/// candidates (enterable, finite score) sorted best first; position `p` of
/// `n` gets `1 − 2p/(n − 1)`, so the best gets +1 and the worst −1.
/// Scores within [`TIE_EPS`] of the first of a run are tied and share the
/// average of their positions (all tied → 0). A lone candidate gets +1 (it
/// is the best). `None` if `chosen` is not among the ranked candidates.
pub fn rank_reward(candidates: &[Candidate], chosen: usize, better: Better) -> Option<f64> {
    // The candidates are an agent's neighbours: rank them on the stack, so
    // that a learning decision allocates nothing (a Vec here cost two
    // allocations a decision). More than ACTIONS candidates are ranked by
    // their first ACTIONS.
    let mut buf = [(0usize, 0.0f64); crate::ACTIONS];
    let mut len = 0;
    for c in candidates
        .iter()
        .filter(|c| c.enterable && c.score.is_finite())
    {
        if len == buf.len() {
            break;
        }
        let key = match better {
            Better::Lower => c.score,
            Better::Higher => -c.score,
        };
        buf[len] = (c.action, key);
        len += 1;
    }
    let ranked = &mut buf[..len];
    if !ranked.iter().any(|&(a, _)| a == chosen) {
        return None;
    }
    let n = ranked.len();
    if n == 1 {
        return Some(1.0);
    }
    ranked.sort_unstable_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
    let mut start = 0;
    while start < n {
        let mut end = start + 1;
        while end < n && ranked[end].1 - ranked[start].1 <= TIE_EPS {
            end += 1;
        }
        if ranked[start..end].iter().any(|&(a, _)| a == chosen) {
            let mean_pos = (start + end - 1) as f64 / 2.0;
            return Some(1.0 - 2.0 * mean_pos / (n as f64 - 1.0));
        }
        start = end;
    }
    unreachable!("chosen action is among the ranked candidates")
}

/// The violation term of `SPEC §7`: −1 if the move violated this step,
/// else +1.
pub fn violation_term(violated: bool) -> f64 {
    if violated { -1.0 } else { 1.0 }
}

/// The absolute difference of two bearings in degrees, in `[0, 180]`.
pub fn angular_distance(a_deg: f64, b_deg: f64) -> f64 {
    let d = (a_deg - b_deg).rem_euclid(360.0);
    if d > 180.0 { 360.0 - d } else { d }
}

/// The terms of one immediate reward (`SPEC §7`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardTerms {
    /// Distance to the final target (pursuer: angular closeness to the
    /// evader's direction), in `[−1, 1]`.
    pub target: f64,
    /// [`violation_term`], ±1.
    pub violation: f64,
    /// Evader with pursuer intel: angular distance from the pursuer's
    /// direction, in `[−1, 1]`; `None` otherwise.
    pub pursuer: Option<f64>,
}

impl RewardTerms {
    /// `r = target + violation (+ pursuer)`, in `[−3, 3]`.
    pub fn total(&self) -> f64 {
        self.target + self.violation + self.pursuer.unwrap_or(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cands(scores: &[(usize, f64, bool)]) -> Vec<Candidate> {
        scores
            .iter()
            .map(|&(action, score, enterable)| Candidate {
                action,
                score,
                enterable,
            })
            .collect()
    }

    #[test]
    fn best_plus_one_worst_minus_one_linear() {
        let c = cands(&[
            (0, 3.0, true),
            (1, 1.0, true),
            (2, 2.0, true),
            (3, 0.5, false),
            (4, 4.0, true),
            (5, 9.0, true),
        ]);
        // Ranked (lower better): 1 (1.0), 2 (2.0), 0 (3.0), 4 (4.0), 5 (9.0); 3 not enterable.
        assert_eq!(rank_reward(&c, 1, Better::Lower), Some(1.0));
        assert_eq!(rank_reward(&c, 2, Better::Lower), Some(0.5));
        assert_eq!(rank_reward(&c, 0, Better::Lower), Some(0.0));
        assert_eq!(rank_reward(&c, 4, Better::Lower), Some(-0.5));
        assert_eq!(rank_reward(&c, 5, Better::Lower), Some(-1.0));
        assert_eq!(rank_reward(&c, 3, Better::Lower), None);
        assert_eq!(rank_reward(&c, 7, Better::Lower), None);
        assert_eq!(rank_reward(&c, 5, Better::Higher), Some(1.0));
        assert_eq!(rank_reward(&c, 1, Better::Higher), Some(-1.0));
    }

    #[test]
    fn ties_share_the_average() {
        let c = cands(&[(0, 1.0, true), (1, 1.0 + 1e-12, true), (2, 2.0, true)]);
        // Positions 0 and 1 tied → value of position 0.5 of 3: 1 - 2*0.5/2 = 0.5.
        assert_eq!(rank_reward(&c, 0, Better::Lower), Some(0.5));
        assert_eq!(rank_reward(&c, 1, Better::Lower), Some(0.5));
        assert_eq!(rank_reward(&c, 2, Better::Lower), Some(-1.0));
        let all = cands(&[(0, 1.0, true), (5, 1.0, true), (6, 1.0, true)]);
        assert_eq!(rank_reward(&all, 5, Better::Higher), Some(0.0));
    }

    #[test]
    fn lone_candidate_and_non_finite_scores() {
        let c = cands(&[(2, 5.0, true), (3, f64::NAN, true), (4, 1.0, false)]);
        assert_eq!(rank_reward(&c, 2, Better::Lower), Some(1.0));
        assert_eq!(rank_reward(&c, 3, Better::Lower), None);
        assert_eq!(rank_reward(&[], 0, Better::Lower), None);
    }

    #[test]
    fn terms_add_up() {
        assert_eq!(violation_term(true), -1.0);
        assert_eq!(violation_term(false), 1.0);
        let t = RewardTerms {
            target: 0.5,
            violation: -1.0,
            pursuer: Some(1.0),
        };
        assert_eq!(t.total(), 0.5);
        assert_eq!(RewardTerms { pursuer: None, ..t }.total(), -0.5);
    }

    #[test]
    fn angular_distance_wraps() {
        assert_eq!(angular_distance(170.0, -170.0), 20.0);
        assert_eq!(angular_distance(-90.0, 90.0), 180.0);
        assert_eq!(angular_distance(45.0, 0.0), 45.0);
        assert_eq!(angular_distance(0.0, 45.0), 45.0);
        assert_eq!(angular_distance(360.0, 0.0), 0.0);
    }
}
