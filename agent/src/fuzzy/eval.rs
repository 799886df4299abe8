//! Evaluation of a Mamdani system (`SPEC §5.1`): a compiled [`Evaluator`]
//! built once per system, evaluating without allocation.
//!
//! Two paths give the same numbers, bit for bit:
//! - the *general path* (any rule base): fuzzify every input once, compute
//!   each rule's firing strength, aggregate the implied sets of the fired
//!   rules on the sample grid, defuzzify;
//! - the *grid path* (rules with every antecedent given, AND, no NOT in the
//!   consequents, `max` aggregation — the five systems of SPEC §5.3): the
//!   rules are indexed by their antecedent tuple in a dense table; only the
//!   combinations of non-zero terms are visited, each output term keeps its
//!   strongest activation, and the aggregated set is
//!   `max_t imp(alpha_t, mu_t(x))` over precomputed samples, summed in one
//!   pass restricted to the active terms' supports. Its cost does not grow
//!   with the rule count.

use super::defuzz::{fuzzylite_defuzz, matlab_defuzz};
use super::fis::{AggMethod, AndMethod, Connective, Defuzz, Fis, FisError, ImpMethod, OrMethod};
use super::mf::Mf;
use nalgebra::Vector2;
use peg_world::geometry::{bearing_of, heading};
use std::cell::RefCell;

/// Where the output sets are sampled for defuzzification (SPEC §5.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sampling {
    /// MATLAB's default: `linspace(lo, hi, 101)`, both end points included.
    #[default]
    Matlab101,
    /// MATLAB end-point grid with `n >= 2` points (`NumSamplePoints`).
    Matlab(usize),
    /// fuzzylite's midpoint rule with `n >= 1` samples,
    /// `x_i = lo + (i + 0.5) (hi - lo) / n`, and fuzzylite's algorithms for
    /// bisector and the maxima (plateaus compared with its 1e-6 tolerance).
    Midpoint(usize),
}

impl Sampling {
    /// Number of sample points.
    pub fn points(self) -> usize {
        match self {
            Sampling::Matlab101 => 101,
            Sampling::Matlab(n) | Sampling::Midpoint(n) => n,
        }
    }
}

/// What an output is when no rule fired for it (its aggregated set is zero
/// on every sample). The [`FireReport`] says so in either case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NoFire {
    /// The midpoint of the output range (MATLAB).
    #[default]
    Midpoint,
    /// NaN (fuzzylite, Octave).
    Nan,
}

/// How an [`Evaluator`] samples, defuzzifies and reports.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalOptions {
    /// Sample grid (default MATLAB's 101 points).
    pub sampling: Sampling,
    /// No-rule-fired policy (default: range midpoint).
    pub no_fire: NoFire,
    /// A rule fires only if its activation is `> 0` and `>= threshold`.
    /// 0 (default) as MATLAB and Octave; fuzzylite 6 uses 1e-6.
    pub activation_threshold: f64,
    /// Outputs defuzzified on the circle (angles in degrees): centroid of
    /// the unit vectors weighted by membership, then `atan2`, in
    /// `(-180, 180]`. SPEC §5.1's documented deviation from MATLAB for
    /// goal-steer. On such an output a term's membership is taken on the
    /// circle (`max` of its MF at `x`, `x - 360`, `x + 360`, so `HW1`
    /// `[-202.5 -180 -157.5]` is the whole triangle around 180), and when the
    /// range is a full turn the MATLAB grid's last point (the first angle
    /// again) gets no weight.
    pub circular: Vec<usize>,
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions::matlab()
    }
}

impl EvalOptions {
    /// MATLAB semantics: 101-point end-point grid, midpoint when nothing
    /// fires, no activation threshold.
    pub fn matlab() -> Self {
        EvalOptions {
            sampling: Sampling::Matlab101,
            no_fire: NoFire::Midpoint,
            activation_threshold: 0.0,
            circular: Vec::new(),
        }
    }

    /// fuzzylite 6 semantics: midpoint rule with `resolution` samples (100
    /// for an imported `.fis`), NaN when nothing fires, activations below
    /// 1e-6 dropped.
    pub fn fuzzylite(resolution: usize) -> Self {
        EvalOptions {
            sampling: Sampling::Midpoint(resolution),
            no_fire: NoFire::Nan,
            activation_threshold: 1e-6,
            circular: Vec::new(),
        }
    }

    /// Marks output `index` as circular (see [`EvalOptions::circular`]).
    pub fn with_circular(mut self, index: usize) -> Self {
        if !self.circular.contains(&index) {
            self.circular.push(index);
        }
        self
    }
}

/// What happened in one evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FireReport {
    /// Rules whose activation passed the threshold.
    pub rules_fired: u32,
    /// Bit `o` set: no rule fired for output `o` (its value is the
    /// [`NoFire`] policy's).
    pub no_fire: u64,
}

impl FireReport {
    /// Did some rule fire for output `o`?
    pub fn fired(&self, o: usize) -> bool {
        o >= 64 || self.no_fire & (1 << o) == 0
    }

    /// Did some rule fire for every output?
    pub fn all_fired(&self) -> bool {
        self.no_fire == 0
    }
}

#[derive(Clone)]
struct OutPre {
    lo: f64,
    hi: f64,
    circular: bool,
    x: Vec<f64>,
    /// On a circular output, the unit vector of each sample's angle.
    dirs: Vec<Vector2<f64>>,
    /// `mu[t * n + s]`.
    mu: Vec<f64>,
    /// Per term: samples `[first, end)` where it is non-zero.
    support: Vec<(usize, usize)>,
    /// Offset of this output's terms in the flat activation table.
    off: usize,
}

#[derive(Clone)]
struct Grid {
    strides: Vec<usize>,
    /// CSR: rules of cell `c` are `cell_rules[cell_start[c]..cell_start[c+1]]`.
    cell_start: Vec<u32>,
    cell_rules: Vec<u32>,
}

const GRID_MAX_INPUTS: usize = 8;
const GRID_MAX_TERMS: usize = 64;
const GRID_MAX_OUT_TERMS: usize = 256;
const GRID_MAX_CELLS: usize = 1 << 22;

/// The grid path's active terms per input: which terms have non-zero
/// membership, their memberships, and how many.
struct ActiveTerms {
    term: [[usize; GRID_MAX_TERMS]; GRID_MAX_INPUTS],
    mu: [[f64; GRID_MAX_TERMS]; GRID_MAX_INPUTS],
    count: [usize; GRID_MAX_INPUTS],
}

/// fuzzylite's `fuzzylite::macheps`, used by its comparisons.
const FL_EPS: f64 = 1e-6;

/// A system compiled for evaluation: sample grids, precomputed output
/// memberships and, where possible, the grid index of the rules.
#[derive(Clone)]
pub struct Evaluator {
    fis: Fis,
    opts: EvalOptions,
    n: usize,
    midpoint: bool,
    in_off: Vec<usize>,
    in_mf: Vec<Mf>,
    outs: Vec<OutPre>,
    n_out_terms: usize,
    ante: Vec<i32>,
    cons: Vec<i32>,
    weight: Vec<f64>,
    or: Vec<bool>,
    grid: Option<Grid>,
}

#[derive(Default)]
struct Scratch {
    mu: Vec<f64>,
    fired: Vec<(u32, f64)>,
    agg: Vec<f64>,
    /// The grid path's buffers, made at its first call on the thread.
    grid: Option<Box<GridScratch>>,
}

/// The grid path's buffers. Sized for the largest system it takes (some
/// 14 KB), they were zeroed on the stack at every call: a `memset` that
/// was about half of a small system's evaluation (a profile of the
/// decision bench). Kept per thread instead: each call resets only the
/// counts and activations of its own system's inputs and output terms,
/// and writes every other entry before it reads it.
struct GridScratch {
    active: ActiveTerms,
    alpha: [f64; GRID_MAX_OUT_TERMS],
    terms: [(usize, f64); GRID_MAX_OUT_TERMS],
}

impl Default for GridScratch {
    fn default() -> GridScratch {
        GridScratch {
            active: ActiveTerms {
                term: [[0usize; GRID_MAX_TERMS]; GRID_MAX_INPUTS],
                mu: [[0f64; GRID_MAX_TERMS]; GRID_MAX_INPUTS],
                count: [0usize; GRID_MAX_INPUTS],
            },
            alpha: [0f64; GRID_MAX_OUT_TERMS],
            terms: [(0usize, 0f64); GRID_MAX_OUT_TERMS],
        }
    }
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

#[inline(always)]
pub(super) fn maxf(a: f64, b: f64) -> f64 {
    if b > a { b } else { a }
}

#[inline(always)]
fn minf(a: f64, b: f64) -> f64 {
    if b < a { b } else { a }
}

/// fuzzylite's `Op::isEq`.
#[inline]
pub(super) fn fl_eq(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() < FL_EPS
}

impl Evaluator {
    /// Compiles `fis` (validated first) with `opts`.
    pub fn new(fis: &Fis, opts: EvalOptions) -> Result<Evaluator, FisError> {
        fis.validate()?;
        let n = opts.sampling.points();
        let midpoint = matches!(opts.sampling, Sampling::Midpoint(_));
        if n < if midpoint { 1 } else { 2 } || n > 1_000_000 {
            return Err(FisError::Invalid(format!(
                "{n} sample points: need 2..=1000000 (1 for midpoint)"
            )));
        }
        if fis.outputs.len() > 64 {
            return Err(FisError::Invalid("at most 64 outputs".into()));
        }
        if opts.activation_threshold.is_nan() || opts.activation_threshold < 0.0 {
            return Err(FisError::Invalid(
                "activation threshold must be >= 0".into(),
            ));
        }
        if let Some(&c) = opts.circular.iter().find(|&&c| c >= fis.outputs.len()) {
            return Err(FisError::Invalid(format!(
                "circular output {c} does not exist"
            )));
        }
        let mut in_off = Vec::new();
        let mut in_mf = Vec::new();
        for v in &fis.inputs {
            in_off.push(in_mf.len());
            in_mf.extend(v.terms.iter().map(|t| t.mf));
        }
        in_off.push(in_mf.len());
        let mut outs = Vec::new();
        let mut off = 0;
        for (o, v) in fis.outputs.iter().enumerate() {
            let [lo, hi] = v.range;
            let x: Vec<f64> = if midpoint {
                let dx = (hi - lo) / n as f64;
                (0..n).map(|i| lo + (i as f64 + 0.5) * dx).collect()
            } else {
                let dx = (hi - lo) / (n - 1) as f64;
                (0..n)
                    .map(|i| if i == n - 1 { hi } else { lo + i as f64 * dx })
                    .collect()
            };
            let circular = opts.circular.contains(&o);
            let dirs = if circular {
                x.iter().map(|&d| heading(d)).collect()
            } else {
                Vec::new()
            };
            // On a circular output whose range is a full turn, MATLAB's last
            // end point is the first one again: it gets no weight.
            let dup_end = circular && !midpoint && hi - lo == 360.0;
            let mut mu = Vec::with_capacity(n * v.terms.len());
            let mut support = Vec::new();
            for t in &v.terms {
                let start = mu.len();
                mu.extend(x.iter().enumerate().map(|(i, &xi)| {
                    if !circular {
                        t.mf.eval(xi)
                    } else if dup_end && i == n - 1 {
                        0.0
                    } else {
                        // membership on the circle
                        maxf(
                            t.mf.eval(xi),
                            maxf(t.mf.eval(xi - 360.0), t.mf.eval(xi + 360.0)),
                        )
                    }
                }));
                let row = &mu[start..];
                let first = row.iter().position(|&m| m != 0.0).unwrap_or(0);
                let end = row.iter().rposition(|&m| m != 0.0).map_or(0, |e| e + 1);
                support.push((first, end.max(first)));
            }
            outs.push(OutPre {
                lo,
                hi,
                circular,
                x,
                dirs,
                mu,
                support,
                off,
            });
            off += v.terms.len();
        }
        let (n_in, n_out) = (fis.inputs.len(), fis.outputs.len());
        let mut ante = Vec::with_capacity(fis.rules.len() * n_in);
        let mut cons = Vec::with_capacity(fis.rules.len() * n_out);
        for r in &fis.rules {
            ante.extend_from_slice(&r.antecedents);
            cons.extend_from_slice(&r.consequents);
        }
        let mut ev = Evaluator {
            fis: fis.clone(),
            n,
            midpoint,
            in_off,
            in_mf,
            outs,
            n_out_terms: off,
            ante,
            cons,
            weight: fis.rules.iter().map(|r| r.weight).collect(),
            or: fis
                .rules
                .iter()
                .map(|r| r.connective == Connective::Or && n_in > 1)
                .collect(),
            grid: None,
            opts,
        };
        ev.grid = ev.build_grid();
        Ok(ev)
    }

    fn build_grid(&self) -> Option<Grid> {
        let fis = &self.fis;
        let n_in = fis.inputs.len();
        if fis.agg_method != AggMethod::Max
            || n_in > GRID_MAX_INPUTS
            || self.n_out_terms > GRID_MAX_OUT_TERMS
            || fis.inputs.iter().any(|v| v.terms.len() > GRID_MAX_TERMS)
            || self.or.iter().any(|&o| o)
            || self.ante.iter().any(|&a| a <= 0)
            || self.cons.iter().any(|&c| c < 0)
        {
            return None;
        }
        let mut strides = vec![0; n_in];
        let mut cells = 1usize;
        for i in (0..n_in).rev() {
            strides[i] = cells;
            cells = cells.checked_mul(fis.inputs[i].terms.len())?;
            if cells > GRID_MAX_CELLS {
                return None;
            }
        }
        let cell_of = |r: usize| -> usize {
            (0..n_in)
                .map(|i| (self.ante[r * n_in + i] as usize - 1) * strides[i])
                .sum()
        };
        let mut counts = vec![0u32; cells + 1];
        for r in 0..fis.rules.len() {
            counts[cell_of(r) + 1] += 1;
        }
        for c in 0..cells {
            counts[c + 1] += counts[c];
        }
        let mut fill = counts.clone();
        let mut cell_rules = vec![0u32; fis.rules.len()];
        for r in 0..fis.rules.len() {
            let c = cell_of(r);
            cell_rules[fill[c] as usize] = r as u32;
            fill[c] += 1;
        }
        Some(Grid {
            strides,
            cell_start: counts,
            cell_rules,
        })
    }

    /// The system this evaluator was built from.
    pub fn fis(&self) -> &Fis {
        &self.fis
    }

    /// The options it was built with.
    pub fn options(&self) -> &EvalOptions {
        &self.opts
    }

    /// Whether [`Evaluator::evaluate`] takes the grid path.
    pub fn uses_grid_path(&self) -> bool {
        self.grid.is_some()
    }

    /// Evaluates the system: `inputs` has one value per input, `outputs` one
    /// slot per output. No allocation (the general path reuses a
    /// thread-local buffer after its first call). SPEC §5.1.
    ///
    /// # Panics
    /// If the slice lengths do not match the system.
    pub fn evaluate(&self, inputs: &[f64], outputs: &mut [f64]) -> FireReport {
        self.evaluate_only(inputs, outputs, u64::MAX)
    }

    /// [`Evaluator::evaluate`] for the outputs whose bit is set in
    /// `wanted` (bit `o` for output `o`): the others are not aggregated
    /// nor defuzzified, their slots are left as they were and their
    /// [`FireReport::fired`] says nothing. The wanted outputs get the
    /// same values, bit for bit: the rules fire the same, and each
    /// output's set is its own.
    ///
    /// # Panics
    /// If the slice lengths do not match the system.
    pub fn evaluate_only(&self, inputs: &[f64], outputs: &mut [f64], wanted: u64) -> FireReport {
        self.check_len(inputs, outputs);
        match &self.grid {
            Some(g) => self.eval_grid(g, inputs, outputs, wanted),
            None => self.eval_general(inputs, outputs, wanted),
        }
    }

    /// Evaluates with the general path even where the grid path applies
    /// (for testing that both agree).
    ///
    /// # Panics
    /// If the slice lengths do not match the system.
    pub fn evaluate_general(&self, inputs: &[f64], outputs: &mut [f64]) -> FireReport {
        self.check_len(inputs, outputs);
        self.eval_general(inputs, outputs, u64::MAX)
    }

    fn check_len(&self, inputs: &[f64], outputs: &[f64]) {
        assert_eq!(inputs.len(), self.fis.inputs.len(), "one value per input");
        assert_eq!(outputs.len(), self.fis.outputs.len(), "one slot per output");
    }

    #[inline]
    fn passes(&self, a: f64) -> bool {
        a > 0.0 && a >= self.opts.activation_threshold
    }

    fn no_fire_value(&self, o: &OutPre) -> f64 {
        match self.opts.no_fire {
            NoFire::Midpoint => (o.lo + o.hi) / 2.0,
            NoFire::Nan => f64::NAN,
        }
    }

    fn eval_grid(&self, g: &Grid, inputs: &[f64], outputs: &mut [f64], wanted: u64) -> FireReport {
        SCRATCH.with(|cell| match cell.try_borrow_mut() {
            Ok(mut sc) => {
                let grid = sc.grid.get_or_insert_with(Box::default);
                self.eval_grid_with(g, grid, inputs, (outputs, wanted))
            }
            Err(_) => {
                self.eval_grid_with(g, &mut GridScratch::default(), inputs, (outputs, wanted))
            }
        })
    }

    fn eval_grid_with(
        &self,
        g: &Grid,
        sc: &mut GridScratch,
        inputs: &[f64],
        (outputs, wanted): (&mut [f64], u64),
    ) -> FireReport {
        sc.active.count[..inputs.len()].fill(0);
        sc.alpha[..self.n_out_terms].fill(0.0);
        let fired = if self.fuzzify(inputs, &mut sc.active) {
            self.fire_grid(g, inputs.len(), &sc.active, &mut sc.alpha)
        } else {
            0
        };
        let mut report = FireReport {
            rules_fired: fired,
            no_fire: 0,
        };
        self.defuzzify_grid(&sc.alpha, &mut sc.terms, (outputs, wanted), &mut report);
        report
    }

    /// The grid path's first phase: each input's terms of non-zero
    /// membership; `false` when some input has none (no rule can fire).
    #[inline]
    fn fuzzify(&self, inputs: &[f64], active: &mut ActiveTerms) -> bool {
        let mut any = true;
        for (i, &x) in inputs.iter().enumerate() {
            for (t, mf) in self.in_mf[self.in_off[i]..self.in_off[i + 1]]
                .iter()
                .enumerate()
            {
                let m = mf.eval(x);
                if m > 0.0 {
                    let c = active.count[i];
                    active.term[i][c] = t;
                    active.mu[i][c] = m;
                    active.count[i] += 1;
                }
            }
            if active.count[i] == 0 {
                any = false;
            }
        }
        any
    }

    /// The second phase: every combination of active terms is one grid
    /// cell, whose rules fire at the combination's strength; each output
    /// term keeps the strongest (aggregation = max). Returns the rules fired.
    #[inline]
    fn fire_grid(&self, g: &Grid, n_in: usize, active: &ActiveTerms, alpha: &mut [f64]) -> u32 {
        let n_out = self.outs.len();
        let prod = self.fis.and_method == AndMethod::Prod;
        let (act_t, act_mu, cnt) = (&active.term, &active.mu, &active.count);
        let mut fired = 0u32;
        let mut idx = [0usize; GRID_MAX_INPUTS];
        'combos: loop {
            let mut f = act_mu[0][idx[0]];
            let mut cell = act_t[0][idx[0]] * g.strides[0];
            for i in 1..n_in {
                let m = act_mu[i][idx[i]];
                f = if prod { f * m } else { minf(f, m) };
                cell += act_t[i][idx[i]] * g.strides[i];
            }
            let (s, e) = (g.cell_start[cell] as usize, g.cell_start[cell + 1] as usize);
            for &r in &g.cell_rules[s..e] {
                let r = r as usize;
                let a = self.weight[r] * f;
                if !self.passes(a) {
                    continue;
                }
                fired += 1;
                for (o, out) in self.outs.iter().enumerate() {
                    let c = self.cons[r * n_out + o];
                    if c > 0 {
                        let k = out.off + c as usize - 1;
                        alpha[k] = maxf(alpha[k], a);
                    }
                }
            }
            let mut i = n_in;
            loop {
                if i == 0 {
                    break 'combos;
                }
                i -= 1;
                idx[i] += 1;
                if idx[i] < cnt[i] {
                    break;
                }
                idx[i] = 0;
            }
        }
        fired
    }

    /// The third phase: each output's implied and aggregated set over the
    /// support of its fired terms, defuzzified; an output with no fired
    /// term gets the no-fire value and its bit in `report.no_fire`.
    #[inline]
    fn defuzzify_grid(
        &self,
        alpha: &[f64],
        terms: &mut [(usize, f64); GRID_MAX_OUT_TERMS],
        (outputs, wanted): (&mut [f64], u64),
        report: &mut FireReport,
    ) {
        for (o, out) in self.outs.iter().enumerate() {
            if wanted & (1 << o) == 0 {
                continue;
            }
            let nt = self.fis.outputs[o].terms.len();
            let mut k = 0;
            let (mut s0, mut s1) = (usize::MAX, 0);
            for t in 0..nt {
                let a = alpha[out.off + t];
                if a > 0.0 {
                    terms[k] = (t * self.n, a);
                    k += 1;
                    let (f, e) = out.support[t];
                    s0 = s0.min(f);
                    s1 = s1.max(e);
                }
            }
            let active = &terms[..k];
            let range = if k == 0 { (0, 0) } else { (s0, s1.max(s0)) };
            let mu = &out.mu;
            let v = match self.fis.imp_method {
                ImpMethod::Min => self.defuzz(out, range, |s| {
                    let mut y = 0.0;
                    for &(base, a) in active {
                        y = maxf(y, minf(a, mu[base + s]));
                    }
                    y
                }),
                ImpMethod::Prod => self.defuzz(out, range, |s| {
                    let mut y = 0.0;
                    for &(base, a) in active {
                        y = maxf(y, a * mu[base + s]);
                    }
                    y
                }),
            };
            outputs[o] = match v {
                Some(v) => v,
                None => {
                    report.no_fire |= 1 << o;
                    self.no_fire_value(out)
                }
            };
        }
    }

    fn eval_general(&self, inputs: &[f64], outputs: &mut [f64], wanted: u64) -> FireReport {
        SCRATCH.with(|cell| match cell.try_borrow_mut() {
            Ok(mut sc) => self.eval_general_with(&mut sc, inputs, (outputs, wanted)),
            Err(_) => self.eval_general_with(&mut Scratch::default(), inputs, (outputs, wanted)),
        })
    }

    fn eval_general_with(
        &self,
        sc: &mut Scratch,
        inputs: &[f64],
        (outputs, wanted): (&mut [f64], u64),
    ) -> FireReport {
        let n_in = inputs.len();
        let n_out = outputs.len();
        let Scratch { mu, fired, agg, .. } = sc;
        mu.clear();
        for (i, &x) in inputs.iter().enumerate() {
            mu.extend(
                self.in_mf[self.in_off[i]..self.in_off[i + 1]]
                    .iter()
                    .map(|m| m.eval(x)),
            );
        }
        fired.clear();
        for r in 0..self.weight.len() {
            let mut f: Option<f64> = None;
            for (i, &a) in self.ante[r * n_in..(r + 1) * n_in].iter().enumerate() {
                if a == 0 {
                    continue;
                }
                let m = mu[self.in_off[i] + a.unsigned_abs() as usize - 1];
                let m = if a < 0 { 1.0 - m } else { m };
                f = Some(match f {
                    None => m,
                    Some(f) if self.or[r] => match self.fis.or_method {
                        OrMethod::Max => maxf(f, m),
                        OrMethod::Probor => f + m - f * m,
                    },
                    Some(f) => match self.fis.and_method {
                        AndMethod::Min => minf(f, m),
                        AndMethod::Prod => f * m,
                    },
                });
            }
            let a = self.weight[r] * f.unwrap_or(0.0);
            if self.passes(a) {
                fired.push((r as u32, a));
            }
        }
        let mut report = FireReport {
            rules_fired: fired.len() as u32,
            no_fire: 0,
        };
        let n = self.n;
        agg.clear();
        agg.resize(n, 0.0);
        for (o, out) in self.outs.iter().enumerate() {
            if wanted & (1 << o) == 0 {
                continue;
            }
            agg.iter_mut().for_each(|y| *y = 0.0);
            let mut touched = false;
            for &(r, a) in fired.iter() {
                let c = self.cons[r as usize * n_out + o];
                if c == 0 {
                    continue;
                }
                touched = true;
                let base = (c.unsigned_abs() as usize - 1) * n;
                let row = &out.mu[base..base + n];
                for (y, &m) in agg.iter_mut().zip(row) {
                    let m = if c < 0 { 1.0 - m } else { m };
                    let v = match self.fis.imp_method {
                        ImpMethod::Min => minf(a, m),
                        ImpMethod::Prod => a * m,
                    };
                    *y = match self.fis.agg_method {
                        AggMethod::Max => maxf(*y, v),
                        AggMethod::Sum => *y + v,
                        AggMethod::Probor => *y + v - *y * v,
                    };
                }
            }
            let range = if touched { (0, n) } else { (0, 0) };
            let agg: &[f64] = agg;
            outputs[o] = match self.defuzz(out, range, |s| agg[s]) {
                Some(v) => v,
                None => {
                    report.no_fire |= 1 << o;
                    self.no_fire_value(out)
                }
            };
        }
        report
    }

    /// Defuzzifies the aggregated set `y` (zero outside `range`); `None`
    /// when its total is zero (no rule fired).
    #[inline]
    #[allow(clippy::needless_range_loop)] // `i` indexes both the samples and `y`
    fn defuzz(&self, out: &OutPre, range: (usize, usize), y: impl Fn(usize) -> f64) -> Option<f64> {
        let (s0, s1) = range;
        if out.circular {
            // The membership-weighted sum of the samples' unit vectors.
            let (mut sy, mut sum) = (0.0, Vector2::zeros());
            for i in s0..s1 {
                let v = y(i);
                sy += v;
                sum += out.dirs[i] * v;
            }
            if sy == 0.0 {
                return None;
            }
            return Some(bearing_of(&sum));
        }
        let x = &out.x;
        match self.fis.defuzz {
            Defuzz::Centroid => {
                let (mut sy, mut sxy) = (0.0, 0.0);
                for i in s0..s1 {
                    let v = y(i);
                    sy += v;
                    sxy += v * x[i];
                }
                if sy == 0.0 { None } else { Some(sxy / sy) }
            }
            method => {
                let n = self.n;
                let total: f64 = (s0..s1).map(&y).sum();
                if total == 0.0 {
                    return None;
                }
                Some(if self.midpoint {
                    fuzzylite_defuzz(method, x, n, &y, out.lo, out.hi)
                } else {
                    matlab_defuzz(method, x, n, &y, total)
                })
            }
        }
    }
}
