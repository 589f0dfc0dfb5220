//! The order a tape's steps run in: grouped by depth and then by kind, so that a model's
//! thousand `p_i - p_j` run as one loop of subtractions and its thousand rows as one loop
//! of linear combinations, instead of a branch on the kind of every step. Steps of one
//! depth read only registers written at lesser depths, so any order among them gives the
//! same values, bit for bit.

use super::tape::{Op, Reg};
use crate::symbolic::Table;
use std::sync::Arc;

/// A step before scheduling: what it writes and how it computes it.
#[derive(Clone, Copy, Debug)]
pub(super) enum Step {
    Op(Op<Reg>),
    /// `Σ c·r[x]` over the terms `start..end`.
    Lin(u32, u32),
}

/// Coefficients and the registers they multiply.
pub(super) type Terms = Vec<(f64, Reg)>;

/// What one loop runs: a kind of step, over `start..end` of that kind's list.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    /// Linear combinations of this many terms, or of any number when 0.
    Lin(u8),
    Add,
    Sub,
    Mul,
    Div,
    Other,
}

/// The most terms of a linear combination whose loop is unrolled: the rows of a loop of
/// one size run without a branch on where each ends.
const UNROLLED: usize = 8;

/// Steps in loops of one kind.
#[derive(Clone, Debug, Default)]
pub(super) struct Schedule {
    loops: Vec<(Kind, u32, u32)>,
    /// `(dest, start, end)` into `coefficients` and `registers`, laid out in the order
    /// the steps run, so that a loop's terms are one run of both.
    lins: Vec<(Reg, u32, u32)>,
    coefficients: Vec<f64>,
    registers: Vec<Reg>,
    /// `(dest, a, b)` of the additions, subtractions, products and quotients.
    binaries: Vec<(Reg, Reg, Reg)>,
    others: Vec<(Reg, Op<Reg>)>,
    /// The loops from `results` on write results (registers from `first_result` on).
    results: usize,
    first_result: Reg,
}

impl Schedule {
    /// Schedules `steps`, a valid order over `registers` registers (each reads only
    /// registers that are inputs, constants or written by an earlier step). The steps
    /// that write registers from `first_result` on write results that no step reads:
    /// they run last, and [`Schedule::run_into`] writes them into an output instead.
    pub fn new(
        steps: &[(Reg, Step)],
        terms: Terms,
        registers: usize,
        first_result: Reg,
    ) -> Schedule {
        let kind = |step: &Step| match *step {
            Step::Lin(a, b) if b - a <= UNROLLED as u32 => Kind::Lin((b - a) as u8),
            Step::Lin(..) => Kind::Lin(0),
            Step::Op(Op::Add(..)) => Kind::Add,
            Step::Op(Op::Sub(..)) => Kind::Sub,
            Step::Op(Op::Mul(..)) => Kind::Mul,
            Step::Op(Op::Div(..)) => Kind::Div,
            Step::Op(_) => Kind::Other,
        };
        // A step's depth: one more than the deepest step it reads; the results' last.
        let mut depth = vec![0u32; registers];
        let mut order: Vec<(u32, Kind, usize)> = Vec::with_capacity(steps.len());
        for (k, (dest, step)) in steps.iter().enumerate() {
            let mut d = 0;
            match *step {
                Step::Op(op) => {
                    op.map(|x| d = d.max(depth[x as usize]));
                }
                Step::Lin(start, end) => {
                    for &(_, x) in &terms[start as usize..end as usize] {
                        d = d.max(depth[x as usize]);
                    }
                }
            }
            depth[*dest as usize] = d + 1;
            let d = if *dest >= first_result {
                u32::MAX
            } else {
                d + 1
            };
            order.push((d, kind(step), k));
        }
        order.sort_unstable();
        let mut s = Schedule::default();
        for &(_, kind, k) in &order {
            let (dest, step) = steps[k];
            let start = match kind {
                Kind::Lin(_) => s.lins.len(),
                Kind::Other => s.others.len(),
                _ => s.binaries.len(),
            } as u32;
            match step {
                Step::Lin(a, b) => {
                    let first = s.coefficients.len() as u32;
                    for &(c, x) in &terms[a as usize..b as usize] {
                        s.coefficients.push(c);
                        s.registers.push(x);
                    }
                    s.lins.push((dest, first, first + b - a));
                }
                Step::Op(Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b)) => {
                    s.binaries.push((dest, a, b))
                }
                Step::Op(op) => s.others.push((dest, op)),
            }
            // A result's loop is not a temporary's, even of one kind.
            let result = dest >= first_result;
            if result && s.results == s.loops.len() {
                s.loops.push((kind, start, start + 1));
                continue;
            }
            match s.loops.last_mut() {
                Some((last, _, end)) if *last == kind => *end = start + 1,
                _ => s.loops.push((kind, start, start + 1)),
            }
            if !result {
                s.results = s.loops.len();
            }
        }
        s.first_result = first_result;
        s
    }

    /// Steps run at each evaluation.
    pub fn len(&self) -> usize {
        self.lins.len() + self.binaries.len() + self.others.len()
    }

    /// Runs every step on the registers `r`, whose count is a power of two (see
    /// [`Masked`]).
    pub fn run(&self, r: &mut [f64], tables: &[Arc<Table>]) {
        self.run_on(&self.loops, &mut Masked::new(r), tables)
    }

    /// Runs every step, writing the results (registers `first_result + k`) into
    /// `out[k]` instead.
    pub fn run_into(&self, r: &mut [f64], out: &mut [f64], tables: &[Arc<Table>]) {
        let (temporaries, results) = self.loops.split_at(self.results);
        let mut r = Masked::new(r);
        self.run_on(temporaries, &mut r, tables);
        let offset = self.first_result;
        self.run_on(results, &mut Apart { r, out, offset }, tables);
    }

    fn run_on<R: Registers + ?Sized>(
        &self,
        loops: &[(Kind, u32, u32)],
        r: &mut R,
        tables: &[Arc<Table>],
    ) {
        for &(kind, start, end) in loops {
            let range = start as usize..end as usize;
            match kind {
                Kind::Lin(0) => {
                    for &(dest, a, b) in &self.lins[range] {
                        let (a, b) = (a as usize, b as usize);
                        let mut terms = self.coefficients[a..b]
                            .iter()
                            .zip(&self.registers[a..b])
                            .map(|(&c, &x)| c * r.get(x));
                        // From the first term, as the unrolled loops sum (an empty sum
                        // is 0).
                        let first = terms.next().unwrap_or(0.0);
                        let v = terms.fold(first, |acc, t| acc + t);
                        r.set(dest, v);
                    }
                }
                Kind::Lin(n) => {
                    let lins = &self.lins[range];
                    let terms = lins[0].1 as usize..lins[lins.len() - 1].2 as usize;
                    let (c, x) = (&self.coefficients[terms.clone()], &self.registers[terms]);
                    match n {
                        1 => unrolled::<1, R>(r, lins, c, x),
                        2 => unrolled::<2, R>(r, lins, c, x),
                        3 => unrolled::<3, R>(r, lins, c, x),
                        4 => unrolled::<4, R>(r, lins, c, x),
                        5 => unrolled::<5, R>(r, lins, c, x),
                        6 => unrolled::<6, R>(r, lins, c, x),
                        7 => unrolled::<7, R>(r, lins, c, x),
                        _ => unrolled::<UNROLLED, R>(r, lins, c, x),
                    }
                }
                Kind::Add => binary(r, &self.binaries[range], |a, b| a + b),
                Kind::Sub => binary(r, &self.binaries[range], |a, b| a - b),
                Kind::Mul => binary(r, &self.binaries[range], |a, b| a * b),
                Kind::Div => binary(r, &self.binaries[range], |a, b| a / b),
                Kind::Other => {
                    for &(dest, op) in &self.others[range] {
                        let v = op.eval(|i| r.get(i), tables);
                        r.set(dest, v);
                    }
                }
            }
        }
    }
}

/// Where steps read their operands and write their values: the registers, or the
/// registers and an output.
trait Registers {
    fn get(&self, x: Reg) -> f64;
    fn set(&mut self, x: Reg, v: f64);
}

/// The registers, whose count is a power of two: an index masked by it is in bounds,
/// which the compiler sees, so that it checks no bounds in the loops (every register a
/// step names is in range, and masking leaves it as it is).
struct Masked<'a> {
    r: &'a mut [f64],
    mask: usize,
}

impl<'a> Masked<'a> {
    #[inline(always)]
    fn new(r: &'a mut [f64]) -> Masked<'a> {
        assert!(r.len().is_power_of_two(), "a tape's registers are padded");
        Masked {
            mask: r.len() - 1,
            r,
        }
    }
}

impl Registers for Masked<'_> {
    #[inline(always)]
    fn get(&self, x: Reg) -> f64 {
        self.r[x as usize & self.mask]
    }
    #[inline(always)]
    fn set(&mut self, x: Reg, v: f64) {
        self.r[x as usize & self.mask] = v
    }
}

/// Operands read from the registers, values written into an output: register
/// `offset + k` is `out[k]`.
struct Apart<'a> {
    r: Masked<'a>,
    out: &'a mut [f64],
    offset: Reg,
}

impl Registers for Apart<'_> {
    #[inline(always)]
    fn get(&self, x: Reg) -> f64 {
        self.r.get(x)
    }
    #[inline(always)]
    fn set(&mut self, x: Reg, v: f64) {
        self.out[(x - self.offset) as usize] = v
    }
}

/// One loop of linear combinations of `N` terms each, whose coefficients and registers
/// are `c` and `x` in order: the same sums, term by term, as the loop over any number.
#[inline(always)]
fn unrolled<const N: usize, R: Registers + ?Sized>(
    r: &mut R,
    lins: &[(Reg, u32, u32)],
    c: &[f64],
    x: &[Reg],
) {
    let (c, x) = (c.as_chunks::<N>().0, x.as_chunks::<N>().0);
    for ((&(dest, ..), c), x) in lins.iter().zip(c).zip(x) {
        // From the first term: `0 + c·x` would turn a product of -0 into +0.
        let mut acc = c[0] * r.get(x[0]);
        for k in 1..N {
            acc += c[k] * r.get(x[k]);
        }
        r.set(dest, acc);
    }
}

/// One loop of one binary operation.
#[inline(always)]
fn binary<R: Registers + ?Sized>(
    r: &mut R,
    steps: &[(Reg, Reg, Reg)],
    f: impl Fn(f64, f64) -> f64,
) {
    for &(dest, a, b) in steps {
        let v = f(r.get(a), r.get(b));
        r.set(dest, v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Interleaved kinds at one depth become one loop each; a step that reads another
    /// runs after it whatever its kind; the values are those of the steps in order.
    #[test]
    fn steps_of_one_depth_and_kind_run_as_one_loop() {
        // Registers 0..3 inputs; 3.. written by the steps, in order.
        let terms = vec![(2.0, 0), (-1.0, 1), (0.5, 3), (3.0, 2)];
        let steps = [
            (3, Step::Op(Op::Sub(0, 1))), // x0 - x1
            (4, Step::Lin(0, 2)),         // 2·x0 - x1
            (5, Step::Op(Op::Sub(1, 2))), // x1 - x2
            (6, Step::Lin(2, 4)),         // 0.5·r3 + 3·x2: depth 2
            (7, Step::Op(Op::Mul(6, 4))), // depth 3
            (8, Step::Op(Op::Call1(crate::symbolic::Func::Sin, 0))),
        ];
        let schedule = Schedule::new(&steps, terms, 9, Reg::MAX);
        assert_eq!(schedule.len(), 6);
        let kinds: Vec<Kind> = schedule.loops.iter().map(|l| l.0).collect();
        assert_eq!(
            kinds,
            [
                Kind::Lin(2),
                Kind::Sub,
                Kind::Other,
                Kind::Lin(2),
                Kind::Mul
            ]
        );
        let mut r = [0.0; 16];
        r[..3].copy_from_slice(&[1.5, -2.0, 0.25]);
        schedule.run(&mut r, &[]);
        let (x0, x1, x2) = (1.5, -2.0, 0.25);
        let r3 = x0 - x1;
        let r6 = 0.5 * r3 + 3.0 * x2;
        assert_eq!(
            r[3..9],
            [
                r3,
                2.0 * x0 - x1,
                x1 - x2,
                r6,
                r6 * (2.0 * x0 - x1),
                f64::sin(x0)
            ]
        );
    }

    /// Rows of every length, the unrolled ones and the longer, interleaved at one depth:
    /// each is its terms summed in order, whichever loop runs it.
    #[test]
    fn linear_combinations_of_every_length_sum_their_terms_in_order() {
        let inputs = 12;
        let value = |x: usize| 1.0 / (x as f64 + 0.3) - 0.7;
        let mut terms = Vec::new();
        let mut steps = Vec::new();
        let mut expected = Vec::new();
        for (k, len) in [3, 11, 1, 8, 3, 5, 0, 9, 2, 3, 7, 4, 6, 1]
            .into_iter()
            .enumerate()
        {
            let start = terms.len() as u32;
            let mut sum = 0.0;
            for j in 0..len {
                let (c, x) = (0.5 + (k * 7 + j) as f64 / 3.0, (k + 5 * j) % inputs);
                terms.push((c, x as Reg));
                sum += c * value(x);
            }
            steps.push(((inputs + k) as Reg, Step::Lin(start, terms.len() as u32)));
            expected.push(sum);
        }
        let schedule = Schedule::new(&steps, terms, inputs + steps.len(), Reg::MAX);
        let mut r: Vec<f64> = (0..inputs + steps.len()).map(value).collect();
        r.resize(r.len().next_power_of_two(), 0.0);
        schedule.run(&mut r, &[]);
        assert_eq!(r[inputs..inputs + steps.len()], expected);
    }
}
