//! Units as a model writes them (`N m/rad`, `kg.m2/s2`, `lb s2/ft2`): read into SI
//! dimensions and a scale, multiplied, divided, raised to rational powers and compared.

/// The SI base dimensions, in this order.
const BASE: [&str; 7] = ["kg", "m", "s", "A", "K", "mol", "cd"];

/// Exponents are kept in twelfths, so that square and cube roots stay exact.
const PARTS: i32 = 12;

/// A unit: its dimension over the SI base units and its size in SI units
/// (`ft` is the dimension of length with scale 0.3048).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    exponents: [i32; 7],
    scale: f64,
}

impl Unit {
    pub const ONE: Unit = Unit {
        exponents: [0; 7],
        scale: 1.0,
    };

    const fn base(k: usize) -> Unit {
        let mut exponents = [0; 7];
        exponents[k] = PARTS;
        Unit {
            exponents,
            scale: 1.0,
        }
    }

    pub const SECOND: Unit = Unit::base(2);

    pub fn times(self, other: Unit) -> Unit {
        let mut exponents = self.exponents;
        for (a, b) in exponents.iter_mut().zip(other.exponents) {
            *a += b;
        }
        Unit {
            exponents,
            scale: self.scale * other.scale,
        }
    }

    pub fn over(self, other: Unit) -> Unit {
        self.times(other.powi(-1))
    }

    pub fn powi(self, n: i32) -> Unit {
        Unit {
            exponents: self.exponents.map(|e| e * n),
            scale: self.scale.powi(n),
        }
    }

    /// `self^(numerator/denominator)`, where its exponents allow it.
    pub fn pow(self, numerator: i32, denominator: i32) -> Option<Unit> {
        if denominator == 0 {
            return None;
        }
        let mut exponents = [0; 7];
        for (out, e) in exponents.iter_mut().zip(self.exponents) {
            let scaled = e.checked_mul(numerator)?;
            if scaled % denominator != 0 {
                return None;
            }
            *out = scaled / denominator;
        }
        Some(Unit {
            exponents,
            scale: self.scale.powf(numerator as f64 / denominator as f64),
        })
    }

    /// How many of `other` one of this is (12 for `ft` to `in`).
    pub fn scale_to(self, other: Unit) -> f64 {
        self.scale / other.scale
    }

    pub fn is_one(self) -> bool {
        self.same(Unit::ONE)
    }

    /// The same dimension and the same size (to rounding: `lb s2/ft` is `slug`).
    pub fn same(self, other: Unit) -> bool {
        self.exponents == other.exponents && self.same_scale(other)
    }

    pub fn same_dimension(self, other: Unit) -> bool {
        self.exponents == other.exponents
    }

    fn same_scale(self, other: Unit) -> bool {
        (self.scale - other.scale).abs() <= 1e-9 * self.scale.abs().max(other.scale.abs())
    }
}

/// Named units, in SI units: the base units and those derived from them that models
/// write, with SI prefixes where marked.
fn named(symbol: &str) -> Option<(Unit, bool)> {
    let base = |k| Unit::base(k);
    let (kg, m, s, a, k) = (base(0), base(1), base(2), base(3), base(4));
    let newton = kg.times(m).over(s.powi(2));
    let joule = newton.times(m);
    let watt = joule.over(s);
    let volt = watt.over(a);
    let scaled = |u: Unit, by: f64| Unit {
        scale: u.scale * by,
        ..u
    };
    let unit = match symbol {
        "1" => (Unit::ONE, false),
        "kg" => (kg, false),
        "g" => (scaled(kg, 1e-3), true),
        "m" => (m, true),
        "s" => (s, true),
        "A" => (a, true),
        "K" => (k, true),
        "mol" => (base(5), true),
        "cd" => (base(6), true),
        "N" => (newton, true),
        "Pa" => (newton.over(m.powi(2)), true),
        "J" => (joule, true),
        "W" => (watt, true),
        "C" => (a.times(s), true),
        "V" => (volt, true),
        "Ohm" | "ohm" | "Ω" => (volt.over(a), true),
        "S" => (a.over(volt), true),
        "F" => (a.times(s).over(volt), true),
        "Wb" => (volt.times(s), true),
        "H" => (volt.times(s).over(a), true),
        "T" => (volt.times(s).over(m.powi(2)), true),
        "Hz" => (s.powi(-1), true),
        "rad" => (Unit::ONE, true),
        "sr" => (Unit::ONE, false),
        "deg" | "°" => (scaled(Unit::ONE, std::f64::consts::PI / 180.0), false),
        "rev" => (scaled(Unit::ONE, 2.0 * std::f64::consts::PI), false),
        "rpm" => (scaled(s.powi(-1), std::f64::consts::PI / 30.0), false),
        "min" => (scaled(s, 60.0), false),
        "h" => (scaled(s, 3600.0), false),
        "l" | "L" => (scaled(m.powi(3), 1e-3), true),
        "bar" => (scaled(newton.over(m.powi(2)), 1e5), true),
        "degC" | "°C" => (k, false),
        "ft" => (scaled(m, 0.3048), false),
        "in" => (scaled(m, 0.0254), false),
        "lb" | "lbf" => (scaled(newton, 4.448_221_615_260_5), false),
        "slug" => (scaled(kg, 4.448_221_615_260_5 / 0.3048), false),
        "psi" => (scaled(newton.over(m.powi(2)), 6_894.757_293_168), false),
        _ => return None,
    };
    Some(unit)
}

const PREFIXES: [(&str, f64); 14] = [
    ("G", 1e9),
    ("M", 1e6),
    ("k", 1e3),
    ("h", 1e2),
    ("da", 1e1),
    ("d", 1e-1),
    ("c", 1e-2),
    ("m", 1e-3),
    ("u", 1e-6),
    ("µ", 1e-6),
    ("μ", 1e-6),
    ("n", 1e-9),
    ("p", 1e-12),
    ("T", 1e12),
];

/// A symbol, possibly with an SI prefix (`mm`, `kN`, `µF`).
fn symbol(text: &str) -> Option<Unit> {
    if let Some((u, _)) = named(text) {
        return Some(u);
    }
    PREFIXES.iter().find_map(|(prefix, by)| {
        let rest = text.strip_prefix(prefix)?;
        match named(rest)? {
            (u, true) => Some(Unit {
                scale: u.scale * by,
                ..u
            }),
            _ => None,
        }
    })
}

/// Reads a unit: factors separated by spaces, `.`, `*` or `·`, each a symbol with an
/// optional exponent (`m2`, `s-2`, `m^2`, `s^(1/2)`); `/` divides by all that follows
/// up to the next `/`; `(…)` groups. `N m/A = V s/rad` (two names for one unit) reads
/// as its first. None if it is not a unit.
pub fn parse(text: &str) -> Option<Unit> {
    let text = text.split(" = ").next()?.trim();
    if text.is_empty() {
        return None;
    }
    let mut reader = Reader {
        chars: text.chars().collect(),
        at: 0,
        depth: 0,
    };
    let u = reader.quotient()?;
    reader.skip_space();
    (reader.at == reader.chars.len()).then_some(u)
}

struct Reader {
    chars: Vec<char>,
    at: usize,
    /// Parentheses open: a unit nested deeper than any unit is not one (and would
    /// otherwise take the stack).
    depth: usize,
}

impl Reader {
    fn peek(&self) -> Option<char> {
        self.chars.get(self.at).copied()
    }

    fn skip_space(&mut self) {
        while self.peek() == Some(' ') {
            self.at += 1;
        }
    }

    fn quotient(&mut self) -> Option<Unit> {
        let mut u = self.product()?;
        loop {
            self.skip_space();
            if self.peek() != Some('/') {
                return Some(u);
            }
            self.at += 1;
            u = u.over(self.product()?);
        }
    }

    fn product(&mut self) -> Option<Unit> {
        self.skip_space();
        let mut u = self.factor()?;
        loop {
            let before = self.at;
            self.skip_space();
            match self.peek() {
                Some('.' | '*' | '·') => self.at += 1,
                Some(c) if self.at > before && (c.is_alphabetic() || c == '(') => {}
                _ => {
                    self.at = before;
                    return Some(u);
                }
            }
            self.skip_space();
            u = u.times(self.factor()?);
        }
    }

    fn factor(&mut self) -> Option<Unit> {
        let base = if self.peek() == Some('(') {
            self.at += 1;
            self.depth += 1;
            if self.depth > 8 {
                return None;
            }
            let u = self.quotient()?;
            self.depth -= 1;
            self.skip_space();
            if self.peek() != Some(')') {
                return None;
            }
            self.at += 1;
            u
        } else {
            let start = self.at;
            if self.peek() == Some('1') {
                self.at += 1;
            } else {
                while self.peek().is_some_and(|c| c.is_alphabetic() || c == '°') {
                    self.at += 1;
                }
            }
            let name: String = self.chars[start..self.at].iter().collect();
            symbol(&name)?
        };
        if self.peek() == Some('^') {
            self.at += 1;
        }
        let (numerator, denominator) = self.exponent()?;
        base.pow(numerator, denominator)
    }

    /// An optional exponent: `2`, `-1`, `(1/2)`; 1 when there is none.
    fn exponent(&mut self) -> Option<(i32, i32)> {
        if self.peek() == Some('(') {
            self.at += 1;
            let n = self.integer()?;
            let d = if self.peek() == Some('/') {
                self.at += 1;
                self.integer()?
            } else {
                1
            };
            if self.peek() != Some(')') {
                return None;
            }
            self.at += 1;
            return Some((n, d));
        }
        if self.peek().is_some_and(|c| c == '-' || c.is_ascii_digit()) {
            return Some((self.integer()?, 1));
        }
        let superscript = match self.peek() {
            Some('²') => Some(2),
            Some('³') => Some(3),
            _ => None,
        };
        if let Some(n) = superscript {
            self.at += 1;
            return Some((n, 1));
        }
        Some((1, 1))
    }

    fn integer(&mut self) -> Option<i32> {
        let start = self.at;
        if self.peek() == Some('-') {
            self.at += 1;
        }
        while self.peek().is_some_and(|c| c.is_ascii_digit()) {
            self.at += 1;
        }
        let digits: String = self.chars[start..self.at].iter().collect();
        digits.parse().ok().filter(|n: &i32| n.abs() <= 12)
    }
}

/// The unit in a documentation string, Modelica style: the first bracket that reads as a
/// unit (`"body mass [kg]"`, `"gravity [m/s2], acting down"`). Brackets that do not read
/// as one are just text.
pub fn in_doc(doc: &str) -> Option<(Unit, std::ops::Range<usize>)> {
    let mut from = 0;
    while let Some(open) = doc[from..].find('[') {
        let open = from + open;
        let close = open + doc[open..].find(']')?;
        if let Some(u) = parse(&doc[open + 1..close]) {
            return Some((u, open + 1..close));
        }
        from = close + 1;
    }
    None
}

impl std::fmt::Display for Unit {
    /// A named unit where one fits (`N`, `Pa`, `m/s`), else SI base units
    /// (`kg m2/s2`), with the scale in front when it is not 1 (`0.3048 m`).
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        const SHOWN: [&str; 24] = [
            "1", "kg", "m", "m2", "m3", "s", "A", "K", "N", "Pa", "N m", "W", "V", "Ohm", "F", "H",
            "V s", "m/s", "m/s2", "N/m", "N s/m", "N s", "m3/s", "kg m2",
        ];
        const OTHERS: [&str; 16] = [
            "ft", "in", "lb", "slug", "ft/s", "ft/s2", "lb/ft", "lb s/ft", "lb s", "lb ft", "psi",
            "deg", "rpm", "min", "h", "bar",
        ];
        for name in SHOWN.iter().chain(&OTHERS) {
            if let Some(u) = parse(name) {
                if u.same(*self) {
                    return write!(f, "{name}");
                }
            }
        }
        for name in SHOWN {
            if let Some(u) = parse(name) {
                if u.same_dimension(*self) {
                    let ratio = self.scale / u.scale;
                    // A prefix where it makes the size exact: `mm`, `cm2`, `kN`.
                    let (symbol, power) = name.split_at(
                        name.find(|c: char| c.is_ascii_digit())
                            .unwrap_or(name.len()),
                    );
                    let power: i32 = power.parse().unwrap_or(1);
                    let simple = symbol != "kg" && symbol.chars().all(char::is_alphabetic);
                    let prefix = PREFIXES.iter().find(|(p, by)| {
                        simple
                            && *p != "µ"
                            && *p != "μ"
                            && (by.powi(power) - ratio).abs() <= 1e-9 * ratio
                    });
                    if let Some((p, _)) = prefix {
                        return write!(f, "{p}{name}");
                    }
                    return write_scaled(f, ratio, name);
                }
            }
        }
        let power = |e: i32| {
            let (n, d) = (e / gcd(e, PARTS), PARTS / gcd(e, PARTS));
            if d == 1 {
                if n == 1 {
                    String::new()
                } else {
                    n.to_string()
                }
            } else {
                format!("^({n}/{d})")
            }
        };
        let side = |positive: bool| {
            BASE.iter()
                .zip(self.exponents)
                .filter(|(_, e)| if positive { *e > 0 } else { *e < 0 })
                .map(|(b, e)| format!("{b}{}", power(e.abs())))
                .collect::<Vec<_>>()
                .join(" ")
        };
        let (up, down) = (side(true), side(false));
        let text = match (up.is_empty(), down.is_empty()) {
            (_, true) => up,
            (true, false) => format!("1/{down}"),
            (false, false) if down.contains(' ') => format!("{up}/({down})"),
            (false, false) => format!("{up}/{down}"),
        };
        write_scaled(f, self.scale, &text)
    }
}

fn write_scaled(f: &mut std::fmt::Formatter, scale: f64, name: &str) -> std::fmt::Result {
    if (scale - 1.0).abs() <= 1e-9 {
        write!(f, "{name}")
    } else {
        write!(f, "{} {name}", significant(scale))
    }
}

/// A number to six significant digits, without trailing zeros.
pub fn significant(v: f64) -> String {
    let parsed: f64 = format!("{v:.5e}").parse().unwrap_or(v);
    crate::symbolic::format_number(parsed)
}

fn gcd(a: i32, b: i32) -> i32 {
    let (mut a, mut b) = (a.abs(), b.abs());
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a.max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_read_as_models_write_them() {
        let n = parse("N").unwrap();
        assert!(parse("kg m/s2").unwrap().same(n));
        assert!(parse("kg.m.s-2").unwrap().same(n));
        assert!(parse("kg*m/s^2").unwrap().same(n));
        assert!(parse("N m/A = V s/rad")
            .unwrap()
            .same(parse("V s").unwrap()));
        assert!(parse("lb s2/ft").unwrap().same(parse("slug").unwrap()));
        assert!(parse("Pa s2/m3").unwrap().same(parse("kg/m4").unwrap()));
        assert!(parse("J/(kg K)").unwrap().same(parse("m2/(s2 K)").unwrap()));
        assert!(parse("mm")
            .unwrap()
            .same(parse("m").unwrap().pow(1, 1).unwrap().times(Unit {
                scale: 1e-3,
                ..Unit::ONE
            })));
        let root = parse("m3/s/Pa^(1/2)").unwrap();
        assert!(root.times(root).same(parse("m6/s2/Pa").unwrap()));
        assert!(!parse("ft").unwrap().same(parse("m").unwrap()));
        assert!(parse("ft").unwrap().same_dimension(parse("m").unwrap()));
        assert!(parse("m/s²").unwrap().same(parse("m/s2").unwrap()));
        assert!(parse("N·m").unwrap().same(parse("J").unwrap()));
        assert!(parse("°").unwrap().same(parse("deg").unwrap()));
        let deep = format!("{}m{}", "(".repeat(1_000_000), ")".repeat(1_000_000));
        for not_a_unit in ["see table 2", "", "0, 6.44; 50", "kgg", "m/", "N m)", &deep] {
            assert_eq!(parse(not_a_unit), None, "{not_a_unit}");
        }
    }

    #[test]
    fn a_doc_string_gives_its_first_bracketed_unit() {
        let (u, range) = in_doc("gravity [m/s2], acting down").unwrap();
        assert!(u.same(parse("m s-2").unwrap()));
        assert_eq!(&"gravity [m/s2], acting down"[range], "m/s2");
        assert!(in_doc("[see note] force [N]")
            .unwrap()
            .0
            .same(parse("N").unwrap()));
        assert!(in_doc("no unit here").is_none());
    }

    #[test]
    fn units_print_by_their_names() {
        let shown = |t: &str| parse(t).unwrap().to_string();
        assert_eq!(shown("kg m/s2"), "N");
        assert_eq!(shown("V/A"), "Ohm");
        assert_eq!(shown("kg m2"), "kg m2");
        assert_eq!(shown("1/s"), "1/s");
        assert_eq!(shown("ft"), "ft");
        assert_eq!(shown("lb/ft"), "lb/ft");
        assert_eq!(shown("lb/in"), "175.127 N/m");
        assert_eq!(shown("mm"), "mm");
        assert_eq!(shown("cm2"), "cm2");
        assert_eq!(shown("kN"), "kN");
        assert_eq!(shown("g"), "0.001 kg");
        assert_eq!(shown("m^(1/2)"), "m^(1/2)");
        assert_eq!(shown("J/(kg K)"), "m2/(s2 K)");
    }
}
