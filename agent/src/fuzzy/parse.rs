//! Reader of MATLAB `.fis` files (`SPEC §5.1`: "Systems are data").
//!
//! Accepts what MATLAB writes (integer rule lines, `Version=2.0`) and what
//! fuzzylite writes (`#` comments, float rule lines such as
//! `1.000 2.000 , 1.000 (1.000) : 1`, empty method names meaning the
//! default). Comments are lines starting with `%`, `#` or `//`. Unknown keys
//! are ignored; every error names its line. The reader never panics.

use super::fis::{
    AggMethod, AndMethod, Connective, Defuzz, Fis, FisError, ImpMethod, OrMethod, Rule, Term,
    Variable,
};
use super::mf::Mf;

struct Entry<'a> {
    key: &'a str,
    value: &'a str,
    line: usize,
}

struct Section<'a> {
    name: &'a str,
    line: usize,
    entries: Vec<Entry<'a>>,
}

fn err<T>(line: usize, message: impl Into<String>) -> Result<T, FisError> {
    Err(FisError::Parse {
        line,
        message: message.into(),
    })
}

impl<'a> Section<'a> {
    fn get(&self, key: &str) -> Option<&Entry<'a>> {
        self.entries.iter().find(|e| e.key == key)
    }

    fn require(&self, key: &str) -> Result<&Entry<'a>, FisError> {
        self.get(key).map_or_else(
            || err(self.line, format!("[{}] has no {key}= line", self.name)),
            Ok,
        )
    }
}

fn unquote(e: &Entry<'_>) -> Result<String, FisError> {
    let v = e.value;
    let inner = match v.strip_prefix('\'') {
        Some(rest) => match rest.strip_suffix('\'') {
            Some(inner) => inner,
            None => return err(e.line, format!("{}: missing closing quote in {v}", e.key)),
        },
        None => v,
    };
    if inner.contains('\'') {
        return err(e.line, format!("{}: stray quote in {v}", e.key));
    }
    if !super::fis::valid_name(inner) {
        return err(e.line, format!("{}: a line break inside the value", e.key));
    }
    Ok(inner.to_string())
}

fn count(e: &Entry<'_>) -> Result<usize, FisError> {
    let s = unquote(e)?;
    match s.trim().parse::<usize>() {
        Ok(n) => Ok(n),
        Err(_) => err(
            e.line,
            format!("{} must be a non-negative integer, got '{s}'", e.key),
        ),
    }
}

fn number(tok: &str) -> Result<f64, String> {
    match tok.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err(format!("'{tok}' is not a finite number")),
        Err(_) => Err(format!("'{tok}' is not a number")),
    }
}

fn numbers(s: &str) -> Result<Vec<f64>, String> {
    s.split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .map(number)
        .collect()
}

fn bracketed(s: &str) -> Option<&str> {
    s.trim().strip_prefix('[')?.strip_suffix(']')
}

fn method<T: Copy + Default>(
    sys: &Section<'_>,
    key: &str,
    from: fn(&str) -> Option<T>,
    names: &[&str],
) -> Result<T, FisError> {
    let Some(e) = sys.get(key) else {
        return Ok(T::default());
    };
    let v = unquote(e)?;
    if v.is_empty() {
        return Ok(T::default());
    }
    match from(&v) {
        Some(m) => Ok(m),
        None => err(
            e.line,
            format!(
                "{key} '{v}' is not supported (supported: {})",
                names.join(", ")
            ),
        ),
    }
}

fn parse_mf(e: &Entry<'_>) -> Result<Term, FisError> {
    let fail = |m: &str| {
        err(
            e.line,
            format!("{}: {m}; expected 'label':'type',[p1 p2 ...]", e.key),
        )
    };
    let Some(rest) = e.value.strip_prefix('\'') else {
        return fail("missing quoted label");
    };
    let Some(q) = rest.find('\'') else {
        return fail("missing closing quote of the label");
    };
    let label = &rest[..q];
    // A lone carriage return is not a line break to the line reader but is
    // to the writer: refused here as `Fis::validate` refuses it.
    if !super::fis::valid_name(label) {
        return fail("a line break inside the label");
    }
    let rest = rest[q + 1..].trim_start();
    let Some(rest) = rest.strip_prefix(':') else {
        return fail("missing ':' after the label");
    };
    let Some(rest) = rest.trim_start().strip_prefix('\'') else {
        return fail("missing quoted type");
    };
    let Some(q) = rest.find('\'') else {
        return fail("missing closing quote of the type");
    };
    let kind = &rest[..q];
    let rest = rest[q + 1..].trim_start();
    let Some(rest) = rest.strip_prefix(',') else {
        return fail("missing ',' after the type");
    };
    let Some(rest) = rest.trim_start().strip_prefix('[') else {
        return fail("missing '['");
    };
    let Some(close) = rest.find(']') else {
        return fail("missing ']'");
    };
    if !rest[close + 1..].trim().is_empty() {
        return fail("unexpected text after ']'");
    }
    let params = match numbers(&rest[..close]) {
        Ok(p) => p,
        Err(m) => return err(e.line, format!("{} '{label}': {m}", e.key)),
    };
    match Mf::new(kind, &params) {
        Ok(mf) => Ok(Term::new(label, mf)),
        Err(m) => err(e.line, format!("{} '{label}': {m}", e.key)),
    }
}

fn parse_variable(sec: &Section<'_>) -> Result<Variable, FisError> {
    let name = unquote(sec.require("Name")?)?;
    let re = sec.require("Range")?;
    let range = match bracketed(re.value).map(numbers) {
        Some(Ok(v)) if v.len() == 2 => [v[0], v[1]],
        Some(Ok(v)) => return err(re.line, format!("Range needs 2 numbers, got {}", v.len())),
        Some(Err(m)) => return err(re.line, format!("Range: {m}")),
        None => {
            return err(
                re.line,
                format!("Range must look like [lo hi], got {}", re.value),
            );
        }
    };
    if range[0] >= range[1] {
        return err(
            re.line,
            format!("Range [{} {}] must have lo < hi", range[0], range[1]),
        );
    }
    let ne = sec.require("NumMFs")?;
    let n = count(ne)?;
    let mut terms = Vec::new();
    for j in 1..=n {
        let key = format!("MF{j}");
        let Some(e) = sec.get(&key) else {
            return err(
                ne.line,
                format!("NumMFs={n} but [{}] has no {key}= line", sec.name),
            );
        };
        terms.push(parse_mf(e)?);
    }
    for e in &sec.entries {
        let extra = e
            .key
            .strip_prefix("MF")
            .and_then(|k| k.parse::<usize>().ok());
        if extra.is_some_and(|k| k == 0 || k > n) {
            return err(e.line, format!("{} but NumMFs={n}", e.key));
        }
    }
    if n == 0 {
        return err(ne.line, "NumMFs must be at least 1");
    }
    Ok(Variable { name, range, terms })
}

fn rule_index(tok: &str) -> Result<i32, String> {
    // The common case, a plain integer, read as one: the float reading
    // was a fifth of loading the default systems. Same value, same range.
    if let Ok(i) = tok.parse::<i32>()
        && i.unsigned_abs() <= 1_000_000_000
    {
        return Ok(i);
    }
    let x = number(tok)?;
    if x.fract() != 0.0 {
        return Err(format!(
            "index {tok} is fractional: hedge codes (.05 somewhat, .2 very, .3 extremely, \
             .4 very very, .01 seldom, .99 any) are not supported"
        ));
    }
    if x.abs() > 1e9 {
        return Err(format!("index {tok} out of range"));
    }
    Ok(x as i32)
}

fn parse_rule(fis: &Fis, text: &str, line: usize) -> Result<Rule, FisError> {
    let fail = |m: String| {
        err(
            line,
            format!("rule: {m}; expected 'i1 .. iN, o1 .. oM (weight) : 1|2'"),
        )
    };
    let Some(colon) = text.rfind(':') else {
        return fail("missing ': connection'".into());
    };
    let connective = match number(text[colon + 1..].trim()) {
        Ok(1.0) => Connective::And,
        Ok(2.0) => Connective::Or,
        Ok(c) => return fail(format!("connection must be 1 (AND) or 2 (OR), got {c}")),
        Err(m) => return fail(format!("connection {m}")),
    };
    let body = &text[..colon];
    let Some(open) = body.find('(') else {
        return fail("missing '(weight)'".into());
    };
    let Some(close) = body[open..].find(')').map(|c| c + open) else {
        return fail("missing ')' after the weight".into());
    };
    if !body[close + 1..].trim().is_empty() {
        return fail("unexpected text between ')' and ':'".into());
    }
    let weight = match number(body[open + 1..close].trim()) {
        Ok(w) => w,
        Err(m) => return fail(format!("weight {m}")),
    };
    let idx = &body[..open];
    let toks =
        |s: &str| -> Result<Vec<i32>, String> { s.split_whitespace().map(rule_index).collect() };
    let (n_in, n_out) = (fis.inputs.len(), fis.outputs.len());
    let (antecedents, consequents) = match idx.split_once(',') {
        Some((a, c)) => {
            if c.contains(',') {
                return fail("more than one ','".into());
            }
            match (toks(a), toks(c)) {
                (Ok(a), Ok(c)) => (a, c),
                (Err(m), _) | (_, Err(m)) => return err(line, format!("rule: {m}")),
            }
        }
        None => match toks(idx) {
            Ok(all) if all.len() == n_in + n_out => {
                let (a, c) = all.split_at(n_in);
                (a.to_vec(), c.to_vec())
            }
            Ok(all) => {
                return fail(format!(
                    "{} indices for {n_in} inputs and {n_out} outputs",
                    all.len()
                ));
            }
            Err(m) => return err(line, format!("rule: {m}")),
        },
    };
    let rule = Rule {
        antecedents,
        consequents,
        weight,
        connective,
    };
    match fis.check_rule(&rule) {
        Ok(()) => Ok(rule),
        Err(m) => err(line, format!("rule: {m}")),
    }
}

/// Section name → (kind, number) for `[InputK]` / `[OutputK]`.
fn numbered(name: &str, prefix: &str) -> Option<usize> {
    let k = name.strip_prefix(prefix)?;
    if k.is_empty() || !k.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    k.parse().ok()
}

/// Reads a `.fis` file from bytes (must be UTF-8; a byte-order mark is
/// skipped).
pub fn parse_fis_bytes(bytes: &[u8]) -> Result<Fis, FisError> {
    match std::str::from_utf8(bytes) {
        Ok(s) => parse_fis(s),
        Err(e) => {
            let line = 1 + bytes[..e.valid_up_to()]
                .iter()
                .filter(|&&b| b == b'\n')
                .count();
            err(line, "the file is not UTF-8 text")
        }
    }
}

/// Reads a `.fis` file (SPEC §5.1). See the module docs for what is accepted.
pub fn parse_fis(text: &str) -> Result<Fis, FisError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut sections: Vec<Section<'_>> = Vec::new();
    let mut rules: Vec<(&str, usize)> = Vec::new();
    let mut rules_line: Option<usize> = None;
    let mut in_rules = false;
    let mut last_line = 1;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        last_line = line;
        let t = raw.trim();
        if t.is_empty() || t.starts_with('%') || t.starts_with('#') || t.starts_with("//") {
            continue;
        }
        if let Some(rest) = t.strip_prefix('[') {
            let Some(name) = rest.strip_suffix(']') else {
                return err(line, format!("section header {t} must end with ']'"));
            };
            let name = name.trim();
            let known = name == "System"
                || name == "Rules"
                || numbered(name, "Input").is_some()
                || numbered(name, "Output").is_some();
            if !known {
                return err(line, format!("unknown section [{name}]"));
            }
            if name == "Rules" {
                if rules_line.is_some() {
                    return err(line, "second [Rules] section");
                }
                rules_line = Some(line);
                in_rules = true;
                continue;
            }
            if let Some(prev) = sections.iter().find(|s| s.name == name) {
                return err(
                    line,
                    format!("second [{name}] section (first at line {})", prev.line),
                );
            }
            in_rules = false;
            sections.push(Section {
                name,
                line,
                entries: Vec::new(),
            });
            continue;
        }
        if in_rules {
            rules.push((t, line));
            continue;
        }
        let Some(sec) = sections.last_mut() else {
            return err(line, "text before the first section (expected [System])");
        };
        let Some((key, value)) = t.split_once('=') else {
            return err(
                line,
                format!("expected Key=value in [{}], got {t}", sec.name),
            );
        };
        let key = key.trim();
        if let Some(prev) = sec.entries.iter().find(|e| e.key == key) {
            return err(
                line,
                format!(
                    "{key} given twice in [{}] (first at line {})",
                    sec.name, prev.line
                ),
            );
        }
        sec.entries.push(Entry {
            key,
            value: value.trim(),
            line,
        });
    }

    let Some(sys) = sections.iter().find(|s| s.name == "System") else {
        return err(1, "missing [System] section");
    };
    let typ = match sys.get("Type") {
        Some(e) => unquote(e)?,
        None => "mamdani".into(),
    };
    if !typ.eq_ignore_ascii_case("mamdani") {
        let line = sys.get("Type").map_or(sys.line, |e| e.line);
        return err(
            line,
            format!("Type '{typ}' is not supported: only Mamdani systems"),
        );
    }
    let mut fis = Fis::new(match sys.get("Name") {
        Some(e) => unquote(e)?,
        None => String::new(),
    });
    if let Some(e) = sys.get("Version") {
        fis.version = unquote(e)?;
    }
    fis.and_method = method(sys, "AndMethod", AndMethod::from_fis_name, AndMethod::NAMES)?;
    fis.or_method = method(sys, "OrMethod", OrMethod::from_fis_name, OrMethod::NAMES)?;
    fis.imp_method = method(sys, "ImpMethod", ImpMethod::from_fis_name, ImpMethod::NAMES)?;
    fis.agg_method = method(sys, "AggMethod", AggMethod::from_fis_name, AggMethod::NAMES)?;
    fis.defuzz = method(sys, "DefuzzMethod", Defuzz::from_fis_name, Defuzz::NAMES)?;

    for (prefix, key) in [("Input", "NumInputs"), ("Output", "NumOutputs")] {
        let ne = sys.require(key)?;
        let n = count(ne)?;
        if n == 0 {
            return err(ne.line, format!("{key} must be at least 1"));
        }
        for s in &sections {
            if numbered(s.name, prefix).is_some_and(|k| k == 0 || k > n) {
                return err(s.line, format!("[{}] but {key}={n}", s.name));
            }
        }
        let mut vars = Vec::new();
        for k in 1..=n {
            let name = format!("{prefix}{k}");
            let Some(sec) = sections.iter().find(|s| s.name == name) else {
                return err(
                    ne.line,
                    format!("{key}={n} but there is no [{name}] section"),
                );
            };
            vars.push(parse_variable(sec)?);
        }
        if prefix == "Input" {
            fis.inputs = vars;
        } else {
            fis.outputs = vars;
        }
    }

    if let Some(e) = sys.get("NumRules") {
        let n = count(e)?;
        if n != rules.len() {
            let what = if rules_line.is_none() {
                "there is no [Rules] section".to_string()
            } else {
                format!("[Rules] has {} rule lines", rules.len())
            };
            return err(e.line, format!("NumRules={n} but {what}"));
        }
    } else if rules_line.is_none() {
        return err(last_line, "missing [Rules] section");
    }
    if rules.is_empty() {
        // A system without rules fires nothing for any input (a file cut
        // after `[Rules]`, say): refused rather than answering midpoints.
        let line = rules_line
            .or_else(|| sys.get("NumRules").map(|e| e.line))
            .unwrap_or(last_line);
        return err(line, "[Rules] has no rules; a system needs at least one");
    }
    for (t, line) in rules {
        let r = parse_rule(&fis, t, line)?;
        fis.rules.push(r);
    }
    // What the reader let through must also be a system the engine takes:
    // the checks above name the line; this one catches what they miss.
    fis.validate()?;
    Ok(fis)
}

impl std::str::FromStr for Fis {
    type Err = FisError;
    fn from_str(s: &str) -> Result<Fis, FisError> {
        parse_fis(s)
    }
}
