//! Range checks of inputs (docs/model.md §2): the one error type for a value outside its
//! allowed range, naming the problem-file key, the value and the allowed range.

/// A parameter value outside its allowed range (docs/model.md §2; problem-file keys).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{key}{}: {reason} (allowed: {allowed})", if value.is_nan() { String::new() } else { format!(" = {}", shown(*value)) })]
pub struct RangeError {
    /// Full problem-file key, e.g. `model.b`.
    pub key: String,
    /// The offending value.
    pub value: f64,
    /// The allowed range, in words.
    pub allowed: String,
    /// Why it is rejected.
    pub reason: String,
}

impl RangeError {
    /// `value` is printed as given; NaN stands for a value that is missing or not a number.
    pub fn new(key: impl Into<String>, value: f64, allowed: impl Into<String>) -> Self {
        let reason = if value.is_finite() {
            "out of range".to_string()
        } else {
            "not a finite number".to_string()
        };
        RangeError {
            key: key.into(),
            value,
            allowed: allowed.into(),
            reason,
        }
    }
}

/// A value as the user would type it: plain decimals, exponent form for very small or large
/// magnitudes (1e-300, not three hundred zeros).
pub fn shown(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e15).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// `text` with every number written out in more than 24 characters (serde prints 1e308 as 309
/// digits) replaced by its [`shown`] form.
pub fn compact_numbers(text: &str) -> String {
    let is_num = |c: char| c.is_ascii_digit() || c == '.';
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find(|c: char| c.is_ascii_digit()) {
        out.push_str(&rest[..i]);
        let len = rest[i..]
            .find(|c: char| !is_num(c))
            .unwrap_or(rest.len() - i);
        let run = &rest[i..i + len];
        match run.parse::<f64>() {
            Ok(v) if len > 24 => out.push_str(&shown(v)),
            _ => out.push_str(run),
        }
        rest = &rest[i + len..];
    }
    out.push_str(rest);
    out
}

/// A serde message about a problem file for its reader: long numbers compacted
/// ([`compact_numbers`]) and Rust's type names after "expected" in words (`f64` → "a number",
/// `i64`, `usize`, … → "a whole number"), which a gear engineer need not know.
pub fn serde_message(text: &str) -> String {
    const WORDS: [(&str, &str); 10] = [
        ("f64", "a number"),
        ("f32", "a number"),
        ("i64", "a whole number"),
        ("i32", "a whole number"),
        ("u64", "a whole number"),
        ("u32", "a whole number"),
        ("u16", "a whole number"),
        ("u8", "a whole number"),
        ("usize", "a whole number >= 0"),
        ("isize", "a whole number"),
    ];
    let mut out = compact_numbers(text);
    for (rust, words) in WORDS {
        let from = format!("expected {rust}");
        let mut at = 0;
        while let Some(i) = out[at..].find(&from).map(|i| i + at) {
            let end = i + from.len();
            // A whole word only: "expected u8" is not the start of "expected u80".
            if out[end..].starts_with(|c: char| c.is_alphanumeric() || c == '_') {
                at = end;
                continue;
            }
            out.replace_range(i..end, &format!("expected {words}"));
            at = i + "expected ".len() + words.len();
        }
    }
    out
}

#[cfg(test)]
#[test]
fn serde_messages_name_types_in_words() {
    assert_eq!(
        serde_message("invalid type: string \"heavy\", expected f64"),
        "invalid type: string \"heavy\", expected a number"
    );
    assert_eq!(
        serde_message("invalid type: floating point `15.5`, expected i64 in `z1`"),
        "invalid type: floating point `15.5`, expected a whole number in `z1`"
    );
    let long = format!("floating point `{}`, expected usize", 1e308);
    assert_eq!(
        serde_message(&long),
        "floating point `1e308`, expected a whole number >= 0"
    );
    // Other words after "expected" are left alone.
    let other = "expected a boolean, expected f64x, expected u80";
    assert_eq!(serde_message(other), other);
}

#[cfg(test)]
#[test]
fn long_numbers_are_compacted_and_short_ones_kept() {
    let long = format!("floating point `{}`, expected usize", 1e308);
    assert_eq!(
        compact_numbers(&long),
        "floating point `1e308`, expected usize"
    );
    let short = "line 12, column 3: 0.5 < 1e-9 and 18446744073709551615";
    assert_eq!(compact_numbers(short), short);
}

/// Check `value` is finite and satisfies `ok`; otherwise a [`RangeError`] naming `key`.
pub fn check_range(
    key: &str,
    value: f64,
    ok: impl Fn(f64) -> bool,
    allowed: &str,
) -> Result<(), RangeError> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(RangeError::new(key, value, allowed))
    }
}

impl RangeError {
    /// The message without the key, for errors attributed to what the user typed (a flag).
    pub fn without_key(&self) -> String {
        let value = if self.value.is_nan() {
            String::new()
        } else {
            format!("{}: ", shown(self.value))
        };
        format!("{value}{} (allowed: {})", self.reason, self.allowed)
    }

    /// A wrong number of entries in a fixed-length list.
    pub fn length(key: impl Into<String>, got: usize, expected: &str) -> Self {
        // No value: the list is not one number (NaN is not printed).
        RangeError {
            key: key.into(),
            value: f64::NAN,
            allowed: expected.to_string(),
            reason: format!("a list of {got} entries"),
        }
    }
}

/// Check a `[lo, hi]` pair: both finite, `lo < hi` (`lo <= hi` unless `strict`); the error
/// shows the whole pair.
pub fn check_ordered(key: &str, lo: f64, hi: f64, strict: bool) -> Result<(), RangeError> {
    let allowed = if strict {
        "[lo, hi] with lo < hi"
    } else {
        "[lo, hi] with lo <= hi"
    };
    check_range(key, lo, |_| true, allowed)?;
    check_range(key, hi, |_| true, allowed)?;
    if hi > lo || (!strict && hi == lo) {
        return Ok(());
    }
    Err(RangeError {
        key: key.into(),
        value: f64::NAN,
        allowed: allowed.into(),
        reason: format!("[{lo}, {hi}] is reversed"),
    })
}

/// Check an integer count against `[min, max]`.
pub fn check_count(key: &str, value: usize, min: usize, max: usize) -> Result<(), RangeError> {
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(RangeError::new(
            key,
            value as f64,
            format!("an integer {min} ..= {max}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_shown_as_typed() {
        let e = |v: f64| RangeError::new("k", v, "x").to_string();
        assert_eq!(e(1e-300), "k = 1e-300: out of range (allowed: x)");
        assert_eq!(e(0.25), "k = 0.25: out of range (allowed: x)");
        assert_eq!(e(-3e20), "k = -3e20: out of range (allowed: x)");
        assert_eq!(
            check_ordered("k", 2.0, 0.1, true)
                .unwrap_err()
                .without_key(),
            "[2, 0.1] is reversed (allowed: [lo, hi] with lo < hi)"
        );
    }
}
