//! TORCS parameter files (`<params>` of `<section>`s holding `<attnum>` and
//! `<attstr>`): the format of every track and car XML. Numbers are converted
//! to SI on reading, as TORCS's `GfParmGetNum` does (libs/tgf/params.cpp).

use std::{
    fmt,
    path::{Path, PathBuf},
};

/// Why a parameter file could not be read.
#[derive(Debug)]
pub enum ParamsError {
    /// The file could not be opened.
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The XML is not well formed.
    Xml {
        /// The file.
        path: PathBuf,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A value is missing or wrong.
    Value {
        /// The file.
        path: PathBuf,
        /// The section path, `Main Track/Track Segments/turn 1`.
        section: String,
        /// What is wrong.
        message: String,
    },
}

impl fmt::Display for ParamsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamsError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            ParamsError::Xml { path, message } => write!(f, "{}: malformed XML: {message}", path.display()),
            ParamsError::Value { path, section, message } => {
                write!(f, "{}: section `{section}`: {message}", path.display())
            }
        }
    }
}

impl std::error::Error for ParamsError {}

/// One `<section>`: numbers (SI), strings, sub-sections, in file order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Section {
    /// The `name` attribute.
    pub name: String,
    /// `attnum` values, converted to SI.
    pub nums: Vec<(String, f64)>,
    /// `attstr` values.
    pub strs: Vec<(String, String)>,
    /// Nested sections.
    pub sections: Vec<Section>,
}

impl Section {
    /// A number by name.
    pub fn num(&self, name: &str) -> Option<f64> {
        self.nums.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
    }

    /// A string by name.
    pub fn str(&self, name: &str) -> Option<&str> {
        self.strs.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_str())
    }

    /// A sub-section by name.
    pub fn section(&self, name: &str) -> Option<&Section> {
        self.sections.iter().find(|s| s.name == name)
    }

    /// A sub-section by a `/`-separated path.
    pub fn path(&self, path: &str) -> Option<&Section> {
        path.split('/').try_fold(self, |s, name| s.section(name))
    }
}

/// A parsed parameter file.
#[derive(Clone, Debug)]
pub struct Params {
    /// Where it was read from.
    pub path: PathBuf,
    /// The `<params>` element as a section.
    pub root: Section,
}

impl Params {
    /// Reads a file. `SYSTEM` entities (`&default-surfaces;`) are resolved
    /// relative to the file, as TORCS does; a missing one is left out.
    pub fn read(path: &Path) -> Result<Params, ParamsError> {
        let bytes = std::fs::read(path).map_err(|source| ParamsError::Io { path: path.into(), source })?;
        // Some TORCS files are Latin-1 in comments; names and values are ASCII.
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let dir = path.parent().unwrap_or(Path::new("."));
        Params::parse(&text, dir, path)
    }

    /// Parses text; `dir` resolves entities, `path` names the file in errors.
    pub fn parse(text: &str, dir: &Path, path: &Path) -> Result<Params, ParamsError> {
        let text = expand_entities(text, dir);
        let doc = roxmltree::Document::parse(&text)
            .map_err(|e| ParamsError::Xml { path: path.into(), message: e.to_string() })?;
        let root = doc.root_element();
        let mut section = Section { name: root.attribute("name").unwrap_or_default().into(), ..Section::default() };
        fill(&mut section, root, path, "")?;
        Ok(Params { path: path.into(), root: section })
    }

    /// An error about a section of this file.
    pub fn error(&self, section: &str, message: impl Into<String>) -> ParamsError {
        ParamsError::Value { path: self.path.clone(), section: section.into(), message: message.into() }
    }

    /// The number `name` of `section` (at path `at`) if it is there, refused
    /// unless it lies in `range`: numbers that parse but make no sense
    /// (NaN, infinite, huge, zero or negative where that is impossible)
    /// stop here, the field named, before they reach the geometry or the
    /// dynamics.
    pub fn num_in(
        &self,
        section: &Section,
        at: &str,
        name: &str,
        range: std::ops::RangeInclusive<f64>,
    ) -> Result<Option<f64>, ParamsError> {
        match section.num(name) {
            Some(v) if !range.contains(&v) => Err(self.error(
                at,
                format!("`{name}` = {v} (SI) is outside {} to {}", range.start(), range.end()),
            )),
            v => Ok(v),
        }
    }
}

fn fill(section: &mut Section, node: roxmltree::Node<'_, '_>, path: &Path, at: &str) -> Result<(), ParamsError> {
    for child in node.children().filter(|n| n.is_element()) {
        let name = child.attribute("name").unwrap_or_default();
        match child.tag_name().name() {
            "section" => {
                let here = if at.is_empty() { name.to_string() } else { format!("{at}/{name}") };
                let mut sub = Section { name: name.into(), ..Section::default() };
                fill(&mut sub, child, path, &here)?;
                section.sections.push(sub);
            }
            "attnum" => {
                let raw = child.attribute("val").unwrap_or_default().trim();
                let bad = |m: String| ParamsError::Value { path: path.into(), section: at.into(), message: m };
                let v = parse_number(raw).ok_or_else(|| bad(format!("`{name}` = `{raw}` is not a number")))?;
                let unit = child.attribute("unit").unwrap_or("");
                // TORCS keeps a value with a unit it does not know (`hour`) as is.
                let factor = unit_factor(unit).unwrap_or(1.0);
                section.nums.push((name.into(), v * factor));
            }
            "attstr" => {
                section.strs.push((name.into(), child.attribute("val").unwrap_or_default().into()));
            }
            _ => {}
        }
    }
    Ok(())
}

/// A number as C's `strtod` reads it: decimal, exponent, or hex (`0x00FF00`
/// colours in object maps).
fn parse_number(raw: &str) -> Option<f64> {
    if let Some(hex) = raw.strip_prefix("0x").or_else(|| raw.strip_prefix("0X")) {
        return i64::from_str_radix(hex, 16).ok().map(|v| v as f64);
    }
    raw.parse().ok()
}

/// Drops the DOCTYPE and replaces `&name;` SYSTEM entities by the files
/// they name (XML parsers do not fetch external entities).
fn expand_entities(text: &str, dir: &Path) -> String {
    let mut entities: Vec<(String, String)> = Vec::new();
    let mut body = text.to_string();
    if let Some(start) = text.find("<!DOCTYPE") {
        let internal = text[start..].find('[').map(|i| start + i);
        let end = match internal {
            Some(open) if text[start..open].find('>').is_none() => {
                text[open..].find("]>").map(|i| open + i + 2)
            }
            _ => text[start..].find('>').map(|i| start + i + 1),
        };
        if let Some(end) = end {
            for decl in text[start..end].split("<!ENTITY").skip(1) {
                let mut words = decl.split_whitespace();
                let (Some(name), Some("SYSTEM")) = (words.next(), words.next()) else { continue };
                if let Some(file) = decl.split('"').nth(1) {
                    let included = std::fs::read(dir.join(file))
                        .map(|b| strip_prolog(&String::from_utf8_lossy(&b)))
                        .unwrap_or_default();
                    entities.push((format!("&{name};"), included));
                }
            }
            body = format!("{}{}", &text[..start], &text[end..]);
        }
    }
    for (reference, content) in entities {
        body = body.replace(&reference, &content);
    }
    drop_undeclared_entities(&body)
}

/// Some TORCS tracks use `&default-objects;` without declaring it; TORCS's
/// parser skips such references, so do the same (XML's own five stay).
fn drop_undeclared_entities(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        let after = &rest[i + 1..];
        let name_len = after.find(';').filter(|&n| {
            n > 0 && after[..n].chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
        });
        match name_len {
            Some(n) if !matches!(&after[..n], "amp" | "lt" | "gt" | "quot" | "apos") => rest = &after[n + 1..],
            _ => {
                out.push('&');
                rest = after;
            }
        }
    }
    out.push_str(rest);
    out
}

fn strip_prolog(text: &str) -> String {
    let mut t = text;
    if let Some(end) = t.find("?>").filter(|_| t.trim_start().starts_with("<?xml")) {
        t = &t[end + 2..];
    }
    t.to_string()
}

/// The factor from a TORCS unit to SI (libs/tgf/params.cpp's table):
/// lengths to m, angles to rad, rpm to rad/s, lbs to kg, pressures to Pa.
/// Compound units (`lbs/in`, `N/m/s`) multiply and divide their parts.
pub fn unit_factor(unit: &str) -> Option<f64> {
    let unit = unit.trim();
    if unit.is_empty() {
        return Some(1.0);
    }
    let mut parts = unit.split('/');
    let mut factor = base_factor(parts.next()?)?;
    for p in parts {
        factor /= base_factor(p)?;
    }
    Some(factor)
}

fn base_factor(u: &str) -> Option<f64> {
    let (name, power) = match u.strip_suffix('2') {
        Some(n) => (n, 2),
        None => (u, 1),
    };
    let f = match name {
        "m" | "M" | "s" | "N" | "kg" | "Kg" | "Pa" | "l" | "N.m" | "Nm" | "rad" | "h" => 1.0,
        "km" => 1000.0,
        "cm" => 0.01,
        "mm" => 0.001,
        "in" | "inch" | "inches" => 0.0254,
        "ft" | "feet" => 0.304_8,
        "deg" => std::f64::consts::PI / 180.0,
        "rpm" | "RPM" => 2.0 * std::f64::consts::PI / 60.0,
        "lbs" | "lb" => 0.453_592_37,
        "g" => 0.001,
        "kPa" => 1000.0,
        "MPa" => 1.0e6,
        "bar" => 1.0e5,
        "%" => 0.01,
        "km/h" => 1.0 / 3.6,
        "mph" => 0.447_04,
        _ => return None,
    };
    Some(f.powi(power))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_match_torcs() {
        assert!((unit_factor("lbs/in").unwrap() * 5500.0 - 98_219.0).abs() < 1.0);
        assert!((unit_factor("deg").unwrap() * 180.0 - std::f64::consts::PI).abs() < 1e-12);
        assert!((unit_factor("rpm").unwrap() - 0.104_719_755).abs() < 1e-9);
        assert!((unit_factor("cm2").unwrap() - 1e-4).abs() < 1e-12);
        assert_eq!(unit_factor("hour"), None);
    }

    #[test]
    fn sections_entities_and_errors() {
        let dir = std::env::temp_dir().join(format!("params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("inc.xml"), "<?xml version=\"1.0\"?>\n<section name=\"inc\"><attnum name=\"k\" val=\"2\"/></section>").unwrap();
        let text = "<?xml version=\"1.0\"?>\n<!DOCTYPE params SYSTEM \"x.dtd\" [\n<!ENTITY inc SYSTEM \"inc.xml\">\n]>\n<params name=\"t\"><section name=\"A\"><attnum name=\"w\" unit=\"mm\" val=\"15\"/><attstr name=\"s\" val=\"v\"/><section name=\"B\">&inc;</section></section></params>";
        let p = Params::parse(text, &dir, Path::new("t.xml")).unwrap();
        assert_eq!(p.root.path("A").unwrap().num("w"), Some(0.015));
        assert_eq!(p.root.path("A").unwrap().str("s"), Some("v"));
        assert_eq!(p.root.path("A/B/inc").unwrap().num("k"), Some(2.0));
        let bad = "<params><section name=\"S\"><attnum name=\"lg\" val=\"ten\"/></section></params>";
        let e = Params::parse(bad, &dir, Path::new("bad.xml")).unwrap_err().to_string();
        assert!(e.contains("bad.xml") && e.contains("`S`") && e.contains("lg"), "{e}");
    }
}
