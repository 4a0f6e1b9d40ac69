//! One record's fields, read by index and named in errors.

use crate::error::{ImportError, Problem};

/// Splits a free-format line (PSS/E RAW and DYR): fields separated by commas and/or blanks,
/// single- or double-quoted strings kept whole (quotes removed, content untrimmed), an
/// empty field between two commas kept as `""` (the format's "default"). Everything after
/// a `/` outside quotes is a comment. Returns the fields and whether a `/` was seen.
pub fn split_free_format(line: &str) -> (Vec<String>, bool) {
    let mut fields = Vec::new();
    let mut cur = String::new();
    // `have`: the current field has started (a character or a quote was read).
    let mut have = false;
    // `pending`: the previous field was ended by a blank, so a comma that follows
    // belongs to the same separator and does not open an empty field.
    let mut pending = false;
    let mut slash = false;
    let mut chars = line.chars();
    while let Some(c) = chars.next() {
        match c {
            '\'' | '"' => {
                for d in chars.by_ref() {
                    if d == c {
                        break;
                    }
                    cur.push(d);
                }
                have = true;
                pending = false;
            }
            ',' => {
                if have || !pending {
                    fields.push(std::mem::take(&mut cur));
                }
                have = false;
                pending = false;
            }
            '/' => {
                slash = true;
                break;
            }
            c if c.is_whitespace() => {
                if have {
                    fields.push(std::mem::take(&mut cur));
                    have = false;
                    pending = true;
                }
            }
            c => {
                cur.push(c);
                have = true;
                pending = false;
            }
        }
    }
    if have {
        fields.push(cur);
    }
    (fields, slash)
}

/// Fields of one record, with what is needed to name an error.
pub struct Record<'a> {
    pub file: &'a str,
    pub line: usize,
    pub kind: &'a str,
    pub fields: Vec<String>,
}

/// Parses a number as the formats write them: Fortran's `D` exponent accepted.
pub fn parse_number(text: &str) -> Option<f64> {
    let t = text.trim();
    if t.is_empty() {
        return None;
    }
    let v: f64 = match t.parse() {
        Ok(v) => v,
        Err(_) => t.replace(['D', 'd'], "e").parse().ok()?,
    };
    v.is_finite().then_some(v)
}

impl<'a> Record<'a> {
    pub fn new(file: &'a str, line: usize, kind: &'a str, fields: Vec<String>) -> Self {
        Record {
            file,
            line,
            kind,
            fields,
        }
    }

    pub fn error(&self, field: &str, problem: Problem) -> ImportError {
        ImportError::at(self.file, self.line, self.kind, field, problem)
    }

    fn raw(&self, index: usize) -> Option<&str> {
        self.fields
            .get(index)
            .map(|s| s.trim())
            .filter(|s| !s.is_empty())
    }

    /// A required number.
    pub fn num(&self, index: usize, name: &str) -> Result<f64, ImportError> {
        match self.raw(index) {
            None => Err(self.error(
                name,
                Problem::MissingField {
                    found: self.fields.len(),
                },
            )),
            Some(t) => parse_number(t).ok_or_else(|| {
                self.error(
                    name,
                    Problem::NotANumber {
                        value: t.to_string(),
                    },
                )
            }),
        }
    }

    /// A number with the format's default when the field is absent or blank.
    pub fn num_or(&self, index: usize, name: &str, default: f64) -> Result<f64, ImportError> {
        match self.raw(index) {
            None => Ok(default),
            Some(_) => self.num(index, name),
        }
    }

    /// A required integer (written as `3` or `3.0`).
    pub fn int(&self, index: usize, name: &str) -> Result<i64, ImportError> {
        let v = self.num(index, name)?;
        if v.fract() != 0.0 || v.abs() > 1e15 {
            return Err(self.error(
                name,
                Problem::NotAnInteger {
                    value: self.raw(index).unwrap_or_default().to_string(),
                },
            ));
        }
        Ok(v as i64)
    }

    pub fn int_or(&self, index: usize, name: &str, default: i64) -> Result<i64, ImportError> {
        match self.raw(index) {
            None => Ok(default),
            Some(_) => self.int(index, name),
        }
    }

    /// A required count of further items (`0` to `100000`).
    pub fn count(&self, index: usize, name: &str) -> Result<usize, ImportError> {
        let v = self.int(index, name)?;
        if (0..=100_000).contains(&v) {
            Ok(v as usize)
        } else {
            Err(self.error(
                name,
                Problem::OutOfRange {
                    value: self.raw(index).unwrap_or_default().to_string(),
                    expected: "a count from 0 to 100000".into(),
                },
            ))
        }
    }

    /// A string field, trimmed, or the default.
    pub fn text_or(&self, index: usize, default: &str) -> String {
        self.raw(index).unwrap_or(default).to_string()
    }

    /// An integer restricted to a set of codes.
    pub fn code_or(
        &self,
        index: usize,
        name: &str,
        default: i64,
        allowed: &[i64],
    ) -> Result<i64, ImportError> {
        let v = self.int_or(index, name, default)?;
        if allowed.contains(&v) {
            Ok(v)
        } else {
            Err(self.error(
                name,
                Problem::OutOfRange {
                    value: self.raw(index).unwrap_or_default().to_string(),
                    expected: format!("one of {allowed:?}"),
                },
            ))
        }
    }

    /// A positive number (a base, a per-unit voltage).
    pub fn positive_or(&self, index: usize, name: &str, default: f64) -> Result<f64, ImportError> {
        let v = self.num_or(index, name, default)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(self.error(
                name,
                Problem::OutOfRange {
                    value: self.raw(index).unwrap_or_default().to_string(),
                    expected: "a positive number".to_string(),
                },
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commas_blanks_quotes_and_comments() {
        let (f, s) = split_free_format("1, 'Bus 2       ', 18, 2,  1 / comment, 3");
        assert_eq!(f, ["1", "Bus 2       ", "18", "2", "1"]);
        assert!(s);
        let (f, _) = split_free_format("     5,      6,'1 ', 5.00000E-3");
        assert_eq!(f, ["5", "6", "1 ", "5.00000E-3"]);
        let (f, _) = split_free_format("1 'GENCLS' 1 23.64 0 /");
        assert_eq!(f, ["1", "GENCLS", "1", "23.64", "0"]);
        let (f, _) = split_free_format("1,,3,");
        assert_eq!(f, ["1", "", "3"]);
        let (f, s) = split_free_format("   0.0000       0.20000");
        assert_eq!(f, ["0.0000", "0.20000"]);
        assert!(!s);
        assert_eq!(parse_number("1.5D-2"), Some(0.015));
        assert_eq!(parse_number("-0.00000E+0"), Some(0.0));
        assert_eq!(parse_number("nan"), None);
        assert_eq!(parse_number("abc"), None);
    }
}
