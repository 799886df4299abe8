//! The data model of a Mamdani system and its MATLAB `.fis` writer
//! (`SPEC §5.1`: "Systems are data").

use super::mf::Mf;
use std::fmt::Write as _;

/// Fuzzy AND (`AndMethod`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AndMethod {
    /// `min` (SPEC §5.1 default).
    #[default]
    Min,
    /// `prod`.
    Prod,
}

/// Fuzzy OR (`OrMethod`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OrMethod {
    /// `max` (default).
    #[default]
    Max,
    /// `probor`: `a + b - a b`.
    Probor,
}

/// Implication (`ImpMethod`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ImpMethod {
    /// `min`: clip (default).
    #[default]
    Min,
    /// `prod`: scale.
    Prod,
}

/// Aggregation (`AggMethod`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AggMethod {
    /// `max` (default).
    #[default]
    Max,
    /// `sum` (unbounded).
    Sum,
    /// `probor`.
    Probor,
}

/// Defuzzification (`DefuzzMethod`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Defuzz {
    /// `centroid` (default).
    #[default]
    Centroid,
    /// `bisector`.
    Bisector,
    /// `mom`: mean of maximum.
    Mom,
    /// `som`: smallest of maximum.
    Som,
    /// `lom`: largest of maximum.
    Lom,
}

macro_rules! names {
    ($t:ty { $($v:ident => $s:literal),* }) => {
        impl $t {
            /// The name used in `.fis` files.
            pub fn fis_name(self) -> &'static str { match self { $(Self::$v => $s),* } }
            /// Parses the `.fis` name.
            pub fn from_fis_name(s: &str) -> Option<Self> { match s { $($s => Some(Self::$v),)* _ => None } }
            /// Every accepted name.
            pub const NAMES: &'static [&'static str] = &[$($s),*];
        }
    };
}
names!(AndMethod { Min => "min", Prod => "prod" });
names!(OrMethod { Max => "max", Probor => "probor" });
names!(ImpMethod { Min => "min", Prod => "prod" });
names!(AggMethod { Max => "max", Sum => "sum", Probor => "probor" });
names!(Defuzz { Centroid => "centroid", Bisector => "bisector", Mom => "mom", Som => "som", Lom => "lom" });

/// A linguistic term: a label and its membership function.
#[derive(Debug, Clone, PartialEq)]
pub struct Term {
    /// Label (`'low'`).
    pub name: String,
    /// Shape and parameters.
    pub mf: Mf,
}

impl Term {
    /// A term from a label and a shape.
    pub fn new(name: impl Into<String>, mf: Mf) -> Term {
        Term {
            name: name.into(),
            mf,
        }
    }
}

/// An input or output variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Name (`'camouflage'`).
    pub name: String,
    /// `[lo, hi]`, `lo < hi`.
    pub range: [f64; 2],
    /// Terms, in file order (rule indices are 1-based positions here).
    pub terms: Vec<Term>,
}

impl Variable {
    /// Index of the term called `name`.
    pub fn term_index(&self, name: &str) -> Option<usize> {
        self.terms.iter().position(|t| t.name == name)
    }
}

/// How a rule's antecedents are combined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Connective {
    /// `: 1`.
    #[default]
    And,
    /// `: 2`.
    Or,
}

/// One rule, MATLAB style: 1-based term indices per input and output; `0` is
/// "don't care" / "no consequent", a negative index is NOT (`1 - mu`).
#[derive(Debug, Clone, PartialEq)]
pub struct Rule {
    /// One entry per input.
    pub antecedents: Vec<i32>,
    /// One entry per output.
    pub consequents: Vec<i32>,
    /// Weight in `[0, 1]`, multiplies the firing strength.
    pub weight: f64,
    /// AND or OR.
    pub connective: Connective,
}

/// A Mamdani fuzzy inference system (the contents of one `.fis` file).
#[derive(Debug, Clone, PartialEq)]
pub struct Fis {
    /// `Name`.
    pub name: String,
    /// `Version` as written (`2.0` by MATLAB, `6.0` by fuzzylite).
    pub version: String,
    /// `AndMethod`.
    pub and_method: AndMethod,
    /// `OrMethod`.
    pub or_method: OrMethod,
    /// `ImpMethod`.
    pub imp_method: ImpMethod,
    /// `AggMethod`.
    pub agg_method: AggMethod,
    /// `DefuzzMethod`.
    pub defuzz: Defuzz,
    /// `[Input1]..`.
    pub inputs: Vec<Variable>,
    /// `[Output1]..`.
    pub outputs: Vec<Variable>,
    /// `[Rules]`.
    pub rules: Vec<Rule>,
}

/// A problem with a `.fis` file or a system (`SPEC §5.1`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FisError {
    /// Syntax or content error at a line of a `.fis` file (1-based).
    #[error("line {line}: {message}")]
    Parse {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A system built in code (or evaluation options) is inconsistent.
    #[error("{0}")]
    Invalid(String),
}

impl FisError {
    /// The line number, for errors read from a file.
    pub fn line(&self) -> Option<usize> {
        match self {
            FisError::Parse { line, .. } => Some(*line),
            FisError::Invalid(_) => None,
        }
    }
}

pub(super) fn valid_name(s: &str) -> bool {
    !s.contains(['\'', '\n', '\r'])
}

impl Fis {
    /// A system with MATLAB's default methods and no variables.
    pub fn new(name: impl Into<String>) -> Fis {
        Fis {
            name: name.into(),
            version: "2.0".into(),
            and_method: AndMethod::Min,
            or_method: OrMethod::Max,
            imp_method: ImpMethod::Min,
            agg_method: AggMethod::Max,
            defuzz: Defuzz::Centroid,
            inputs: Vec::new(),
            outputs: Vec::new(),
            rules: Vec::new(),
        }
    }

    /// Index of the input called `name`.
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|v| v.name == name)
    }

    /// Index of the output called `name`.
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|v| v.name == name)
    }

    /// Checks everything the reader checks: names writable, ranges
    /// `lo < hi`, membership parameters, rule sizes, indices and weights.
    pub fn validate(&self) -> Result<(), FisError> {
        let bad = |m: String| Err(FisError::Invalid(m));
        if !valid_name(&self.name) || !valid_name(&self.version) {
            return bad("system name and version must not contain quotes or line breaks".into());
        }
        if self.inputs.is_empty() || self.outputs.is_empty() {
            return bad("a system needs at least one input and one output".into());
        }
        for (kind, vars) in [("input", &self.inputs), ("output", &self.outputs)] {
            for (i, v) in vars.iter().enumerate() {
                let at = format!("{kind} {} '{}'", i + 1, v.name);
                if !valid_name(&v.name) {
                    return bad(format!("{at}: name must not contain quotes or line breaks"));
                }
                let [lo, hi] = v.range;
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return bad(format!(
                        "{at}: range must be finite with lo < hi, got [{lo} {hi}]"
                    ));
                }
                if v.terms.is_empty() {
                    return bad(format!("{at}: no membership functions"));
                }
                for (j, t) in v.terms.iter().enumerate() {
                    if !valid_name(&t.name) {
                        return bad(format!(
                            "{at}, MF{}: label must not contain quotes or line breaks",
                            j + 1
                        ));
                    }
                    if let Err(e) = t.mf.validate() {
                        return bad(format!("{at}, MF{} '{}': {e}", j + 1, t.name));
                    }
                }
            }
        }
        for (r, rule) in self.rules.iter().enumerate() {
            if let Err(m) = self.check_rule(rule) {
                return bad(format!("rule {}: {m}", r + 1));
            }
        }
        Ok(())
    }

    /// Checks one rule against this system's variables.
    pub(crate) fn check_rule(&self, rule: &Rule) -> Result<(), String> {
        if rule.antecedents.len() != self.inputs.len() {
            return Err(format!(
                "{} antecedent entries for {} inputs",
                rule.antecedents.len(),
                self.inputs.len()
            ));
        }
        if rule.consequents.len() != self.outputs.len() {
            return Err(format!(
                "{} consequent entries for {} outputs",
                rule.consequents.len(),
                self.outputs.len()
            ));
        }
        for (kind, idx, vars) in [
            ("input", &rule.antecedents, &self.inputs),
            ("output", &rule.consequents, &self.outputs),
        ] {
            for (k, (&i, v)) in idx.iter().zip(vars.iter()).enumerate() {
                if i.unsigned_abs() as usize > v.terms.len() {
                    return Err(format!(
                        "{kind} {} index {i} out of range (variable '{}' has {} MFs)",
                        k + 1,
                        v.name,
                        v.terms.len()
                    ));
                }
            }
        }
        if rule.antecedents.iter().all(|&i| i == 0) {
            return Err("every antecedent is 0 (don't care): the rule has no condition".into());
        }
        if !(0.0..=1.0).contains(&rule.weight) {
            return Err(format!("weight must be in [0, 1], got {}", rule.weight));
        }
        Ok(())
    }

    /// Writes the system as a MATLAB `.fis` file (MATLAB's layout; numbers
    /// in Rust's shortest round-trip form, so reading the text back gives an
    /// identical [`Fis`]).
    pub fn to_fis_string(&self) -> Result<String, FisError> {
        self.validate()?;
        let mut s = String::new();
        let _ = writeln!(s, "[System]");
        let _ = writeln!(s, "Name='{}'", self.name);
        let _ = writeln!(s, "Type='mamdani'");
        let _ = writeln!(s, "Version={}", self.version);
        let _ = writeln!(s, "NumInputs={}", self.inputs.len());
        let _ = writeln!(s, "NumOutputs={}", self.outputs.len());
        let _ = writeln!(s, "NumRules={}", self.rules.len());
        let _ = writeln!(s, "AndMethod='{}'", self.and_method.fis_name());
        let _ = writeln!(s, "OrMethod='{}'", self.or_method.fis_name());
        let _ = writeln!(s, "ImpMethod='{}'", self.imp_method.fis_name());
        let _ = writeln!(s, "AggMethod='{}'", self.agg_method.fis_name());
        let _ = writeln!(s, "DefuzzMethod='{}'", self.defuzz.fis_name());
        for (kind, vars) in [("Input", &self.inputs), ("Output", &self.outputs)] {
            for (i, v) in vars.iter().enumerate() {
                let _ = writeln!(s);
                let _ = writeln!(s, "[{kind}{}]", i + 1);
                let _ = writeln!(s, "Name='{}'", v.name);
                let _ = writeln!(s, "Range=[{} {}]", v.range[0], v.range[1]);
                let _ = writeln!(s, "NumMFs={}", v.terms.len());
                for (j, t) in v.terms.iter().enumerate() {
                    let p: Vec<String> = t.mf.params().iter().map(|x| format!("{x}")).collect();
                    let _ = writeln!(
                        s,
                        "MF{}='{}':'{}',[{}]",
                        j + 1,
                        t.name,
                        t.mf.type_name(),
                        p.join(" ")
                    );
                }
            }
        }
        let _ = writeln!(s);
        let _ = writeln!(s, "[Rules]");
        for r in &self.rules {
            let a: Vec<String> = r.antecedents.iter().map(|i| i.to_string()).collect();
            let c: Vec<String> = r.consequents.iter().map(|i| i.to_string()).collect();
            let conn = match r.connective {
                Connective::And => 1,
                Connective::Or => 2,
            };
            let _ = writeln!(
                s,
                "{}, {} ({}) : {conn}",
                a.join(" "),
                c.join(" "),
                r.weight
            );
        }
        Ok(s)
    }
}
