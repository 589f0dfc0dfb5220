//! The compiled program as C, for the exports: each tape a straight-line function over
//! the slots `[x | time | parameters | modes]`, every shared subexpression computed once,
//! as the solver's own evaluation does.

use super::tape::{Op, Reg, Tape};
use super::Program;
use crate::symbolic::{simplify_substituted, CmpOp, Expr, Func, Interpolation, Sym};
use std::fmt::Write;

/// A C `double` literal that reads back to the same value.
pub fn c_number(v: f64) -> String {
    if v.is_nan() {
        "NAN".to_string()
    } else if v.is_infinite() {
        if v > 0.0 { "INFINITY" } else { "(-INFINITY)" }.to_string()
    } else if v < 0.0 {
        // Rust's shortest round-trip form is a valid C literal: `0.1`, `3.0`, `1e-5`.
        format!("({v:?})")
    } else {
        format!("{v:?}")
    }
}

/// What every generated file needs once: tables as bgl interpolates them, `sign`.
pub const C_PRELUDE: &str = r#"#include <math.h>
#include <string.h>

/* Interpolation in a table of n points, as bgl does it: linear inside, the end values
   outside; `steps` gives the slope table's form (constant on each segment, zero
   outside). An x given twice is a jump: the value at it is the one after. */
static inline double bgl_table(const double *xs, const double *ys, int n, int steps, double x)
{
    int lo = 0, hi = n, i;
    if (x != x) return x;
    if (!steps) {
        if (x <= xs[0]) return ys[0];
        if (x >= xs[n - 1]) return ys[n - 1];
    } else if (x < xs[0] || x >= xs[n - 1]) {
        return 0.0;
    }
    while (lo < hi) { /* the first point above x */
        int mid = (lo + hi) / 2;
        if (xs[mid] <= x) lo = mid + 1; else hi = mid;
    }
    i = lo - 1;
    if (i < 0) i = 0;
    if (i > n - 2) i = n - 2;
    if (steps) return ys[i];
    return ys[i] + (x - xs[i]) / (xs[i + 1] - xs[i]) * (ys[i + 1] - ys[i]);
}

static inline double bgl_sign(double x) { return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0); }
"#;

fn c_function(f: Func) -> &'static str {
    match f {
        Func::Abs => "fabs",
        Func::Min => "fmin",
        Func::Max => "fmax",
        Func::Sign => "bgl_sign",
        f => f.name(),
    }
}

fn c_relation(op: CmpOp) -> &'static str {
    match op {
        CmpOp::Ne => "!=",
        op => op.text(),
    }
}

impl Tape {
    /// Writes the tape as `static void NAME(const double *in, double *out)`: `in` holds
    /// its input slots, `out` gets one value per expression.
    pub fn write_c(&self, name: &str, out: &mut String) {
        let first_temp = self.first_temp();
        let x = |r: Reg| -> String {
            let r = r as usize;
            if r < self.inputs {
                format!("in[{r}]")
            } else if r < first_temp {
                c_number(self.registers[r])
            } else {
                format!("r{}", r - first_temp)
            }
        };
        for (k, t) in self.tables.iter().enumerate() {
            let list = |v: &[f64]| {
                v.iter()
                    .map(|v| c_number(*v))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let n = t.xs.len();
            let _ = writeln!(
                out,
                "static const double {name}_x{k}[{n}] = {{{}}};",
                list(&t.xs)
            );
            let _ = writeln!(
                out,
                "static const double {name}_y{k}[{n}] = {{{}}};",
                list(&t.ys)
            );
        }
        let _ = writeln!(
            out,
            "static inline void {name}(const double *in, double *out)\n{{"
        );
        let _ = writeln!(out, "    (void)in; (void)out;");
        let truth = |c: String| format!("(({c}) ? 1.0 : 0.0)");
        for (k, op) in self.code.iter().enumerate() {
            let value = match *op {
                Op::Add(a, b) => format!("{} + {}", x(a), x(b)),
                Op::Sub(a, b) => format!("{} - {}", x(a), x(b)),
                Op::Mul(a, b) => format!("{} * {}", x(a), x(b)),
                Op::Div(a, b) => format!("{} / {}", x(a), x(b)),
                Op::Neg(a) => format!("-{}", x(a)),
                Op::Powi(a, e) => format!("pow({}, {e}.0)", x(a)),
                Op::Powf(a, b) => format!("pow({}, {})", x(a), x(b)),
                Op::Call1(f, a) => format!("{}({})", c_function(f), x(a)),
                Op::Call2(f, a, b) => format!("{}({}, {})", c_function(f), x(a), x(b)),
                Op::Cmp(c, a, b) => truth(format!("{} {} {}", x(a), c_relation(c), x(b))),
                Op::And(a, b) => truth(format!("{} != 0.0 && {} != 0.0", x(a), x(b))),
                Op::Or(a, b) => truth(format!("{} != 0.0 || {} != 0.0", x(a), x(b))),
                Op::Not(a) => truth(format!("{} == 0.0", x(a))),
                Op::Select(c, a, b) => format!("{} != 0.0 ? {} : {}", x(c), x(a), x(b)),
                Op::Table(t, a) => {
                    let table = &self.tables[t as usize];
                    let steps = table.interpolation == Interpolation::Steps;
                    format!(
                        "bgl_table({name}_x{t}, {name}_y{t}, {}, {}, {})",
                        table.xs.len(),
                        steps as u8,
                        x(a)
                    )
                }
            };
            let _ = writeln!(out, "    const double r{k} = {value};");
        }
        for (i, &r) in self.results.iter().enumerate() {
            let _ = writeln!(out, "    out[{i}] = {};", x(r));
        }
        let _ = writeln!(out, "}}\n");
    }
}

impl Program {
    /// A tape of expressions in parameters and constants (start values, parameters bound
    /// to others) over the program's slots: `constant` gives the value of each symbol
    /// that is a constant, the parameters are read from their slots.
    pub fn parameter_tape(&self, exprs: &[Expr], constant: &dyn Fn(Sym) -> Option<f64>) -> Tape {
        let slot = |s: Sym| -> Option<Expr> {
            match self.parameters.iter().position(|p| *p == s) {
                Some(j) => Some(Expr::Sym(Sym((self.first_parameter + j) as u32))),
                None => constant(s).map(Expr::Num),
            }
        };
        let folded: Vec<Expr> = exprs
            .iter()
            .map(|e| simplify_substituted(e, &slot))
            .collect();
        Tape::new(&folded, self.slots.len())
    }

    /// Writes the program as C: sizes as `#define`s, the Jacobian's pattern, each
    /// relation's text and its value after a crossing, and the functions `bgl_rhs`,
    /// `bgl_jacobian_analytic`, `bgl_outputs`, `bgl_stops`, `bgl_gaps` (the event indicators) and
    /// `bgl_live` (each relation's truth), `bgl_crossings` (for each relation in time
    /// alone, when it switches and its gap's rate). An ODE only: `m` is 0.
    pub fn write_c(&self, out: &mut String) {
        let defines = [
            ("BGL_STATES", self.n),
            ("BGL_TIME", self.width()),
            ("BGL_FIRST_PARAMETER", self.first_parameter),
            ("BGL_PARAMETERS", self.parameters.len()),
            ("BGL_FIRST_MODE", self.first_mode),
            ("BGL_RELATIONS", self.relations.len()),
            ("BGL_SLOTS", self.slots.len()),
            ("BGL_OUTPUTS", self.outputs.len()),
            ("BGL_STOPS", self.stops.len()),
            ("BGL_JACOBIAN_ENTRIES", self.jacobian.positions.len()),
            ("BGL_TIME_RELATIONS", self.time_relations.len()),
            ("BGL_SLOPES", self.slope_relations.len()),
            ("BGL_RATES", self.rate_relations.len()),
            ("BGL_INPUT_RATES", self.input_rates.len()),
            ("BGL_CORNER_TABLES", self.corner_tables.len()),
        ];
        for (name, value) in defines {
            let _ = writeln!(out, "#define {name} {value}");
        }
        let list = |v: &mut dyn Iterator<Item = String>| {
            let items: Vec<String> = v.collect();
            if items.is_empty() {
                "0".to_string()
            } else {
                items.join(", ")
            }
        };
        let positions = &self.jacobian.positions;
        let _ = writeln!(
            out,
            "\n/* The Jacobian's entries: row (derivative) and column (state). */\n\
             static const int bgl_jacobian_rows[] = {{{}}};\n\
             static const int bgl_jacobian_columns[] = {{{}}};",
            list(&mut positions.iter().map(|p| p.0.to_string())),
            list(&mut positions.iter().map(|p| p.1.to_string())),
        );
        let after = |direction: f64| {
            list(
                &mut self
                    .relations
                    .iter()
                    .map(|r| (r.op.after_crossing(direction) as u8).to_string()),
            )
        };
        let _ = writeln!(
            out,
            "/* Whether each relation holds just after its gap crosses zero upwards, and\n   \
             downwards. */\n\
             static const int bgl_after_rising[] = {{{}}};\n\
             static const int bgl_after_falling[] = {{{}}};",
            after(1.0),
            after(-1.0)
        );
        let _ = writeln!(
            out,
            "static const char *const bgl_relation_text[] = {{{}}};\n",
            list(&mut self.relations.iter().map(|r| c_string(&r.label)))
        );
        let _ = writeln!(
            out,
            "/* The relations in time alone: each switches at a time known in advance. */\n\
             static const int bgl_time_relation[] = {{{}}};\n",
            list(&mut self.time_relations.iter().map(|k| k.to_string()))
        );
        let _ = writeln!(
            out,
            "/* The relations whose gaps' peaks are watched (their rates in bgl_slopes), and\n   \
             those with a sine of time (its rate a in bgl_switch_rates: they switch every\n   \
             pi/|a|); a relation that would switch more than BGL_MOST_WATCHED_SWITCHES\n   \
             times in a run is not watched. */\n\
             static const int bgl_slope_relation[] = {{{}}};\n\
             static const int bgl_rate_relation[] = {{{}}};\n\
             #define BGL_MOST_WATCHED_SWITCHES {}\n\
             /* Steps the shortest period of the inputs' sines (rates in bgl_input_rates)\n   \
             holds at least, unless the experiment gives a largest step. */\n\
             #define BGL_STEPS_PER_INPUT_PERIOD {}\n",
            list(&mut self.slope_relations.iter().map(|k| k.to_string())),
            list(&mut self.rate_relations.iter().map(|k| k.to_string())),
            c_number(super::MOST_WATCHED_SWITCHES),
            c_number(super::STEPS_PER_INPUT_PERIOD),
        );
        let mut first = vec![0];
        for xs in &self.corner_tables {
            first.push(first.last().unwrap_or(&0) + xs.len());
        }
        let _ = writeln!(
            out,
            "/* The points of each table read in time, one table after another (table k's from\n   \
             bgl_corner_first[k]), and the line a*time + c that reads it (a, c from\n   \
             bgl_corner_lines): its corners are at times (x - c)/a. */\n\
             static const double bgl_corner_points[] = {{{}}};\n\
             static const int bgl_corner_first[] = {{{}}};\n",
            list(&mut self.corner_tables.iter().flatten().map(|x| c_number(*x))),
            list(&mut first.iter().map(|k| k.to_string())),
        );
        self.corners.write_c("bgl_corner_lines", out);
        self.rhs.write_c("bgl_rhs", out);
        self.slopes.write_c("bgl_slopes", out);
        self.rates.write_c("bgl_switch_rates", out);
        self.input_rates.write_c("bgl_input_rates", out);
        self.crossings.write_c("bgl_crossings", out);
        self.jacobian.values.write_c("bgl_jacobian_analytic", out);
        self.outputs.write_c("bgl_outputs", out);
        self.stops.write_c("bgl_stops", out);
        self.gaps.write_c("bgl_gaps", out);
        self.live.write_c("bgl_live", out);
    }
}

/// A C string literal.
pub fn c_string(text: &str) -> String {
    let mut s = String::from("\"");
    for c in text.chars() {
        match c {
            '"' => s.push_str("\\\""),
            '\\' => s.push_str("\\\\"),
            '\n' => s.push_str("\\n"),
            c if c.is_ascii() && !c.is_ascii_control() => s.push(c),
            // Anything else as its UTF-8 bytes, so that the file stays ASCII.
            c => {
                let mut buf = [0u8; 4];
                for b in c.encode_utf8(&mut buf).bytes() {
                    let _ = write!(s, "\\{b:03o}");
                }
            }
        }
    }
    s.push('"');
    s
}
