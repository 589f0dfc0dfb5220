//! The bond graph drawn as SVG, with no Graphviz: elements and junctions as labels,
//! bonds as lines with their half-arrow (power's direction), causal stroke (a bar at the
//! end that receives effort) and number. Components are boxes unless expanded; storage in
//! derivative causality is red and the elements of algebraic loops orange, as 20-sim
//! colours them.

use super::layout::layered;
use crate::graph::End;
use crate::pipeline::Analysis;
use petgraph::stable_graph::NodeIndex;
use std::collections::{HashMap, HashSet};
use std::fmt::Write;

const FONT: f64 = 13.0;
/// Sans-serif's mean advance at 13 px: labels are sized from it, generously.
const ADVANCE: f64 = 8.0;
const MARGIN: f64 = 20.0;
/// The distance between bonds drawn side by side.
const PARALLEL: f64 = 14.0;
const DERIVATIVE: &str = "#d62728";
const LOOP: &str = "#e67e00";

/// What a drawn node is.
#[derive(Clone, Debug, PartialEq)]
enum Shape {
    /// `I: mass`, one line.
    Element,
    /// `0` or `1`, with the junction's name beneath.
    Junction(&'static str),
    /// A component instance, collapsed: its name in a box.
    Component,
}

struct Drawn {
    /// The node's name in the model, or the instance's.
    name: String,
    label: String,
    shape: Shape,
    colour: Option<&'static str>,
}

impl Drawn {
    fn size(&self) -> (f64, f64) {
        let text = self.label.chars().count() as f64 * ADVANCE;
        match self.shape {
            Shape::Element => (text + 8.0, FONT + 8.0),
            Shape::Junction(_) => (text.max(2.0 * ADVANCE) + 8.0, 2.0 * FONT + 12.0),
            Shape::Component => (text + 20.0, FONT + 18.0),
        }
    }
}

/// A drawn bond: from the drawn node `tail` to `head`.
struct DrawnBond {
    tail: usize,
    head: usize,
    number: u32,
    stroke: End,
}

/// The bond graph as an SVG picture. With `expand`, the elements inside components are
/// drawn; otherwise each component instance is one box with the bonds to its ports.
pub fn graph_svg(a: &Analysis, expand: bool) -> String {
    let (nodes, bonds) = view(a, expand);
    // Bonds between the same two nodes (a component's several ports) are drawn side by
    // side, PARALLEL apart, and the nodes made tall enough for them.
    let mut between: HashMap<(usize, usize), usize> = HashMap::new();
    let side: Vec<usize> = bonds
        .iter()
        .map(|b| {
            let count = between.entry(pair(b)).or_insert(0);
            *count += 1;
            *count - 1
        })
        .collect();
    let mut sizes: Vec<(f64, f64)> = nodes.iter().map(Drawn::size).collect();
    for (&(a, b), &count) in &between {
        for v in [a, b] {
            sizes[v].1 = sizes[v].1.max(count as f64 * PARALLEL + 6.0);
        }
    }
    let edges: Vec<(usize, usize)> = bonds.iter().map(|b| (b.tail, b.head)).collect();
    let (centres, (w, h)) = layered(&sizes, &edges);
    let at = |v: usize| (centres[v].0 + MARGIN, centres[v].1 + MARGIN + FONT * 2.0);
    let shown: Vec<(&str, &str)> = [
        (DERIVATIVE, "derivative causality"),
        (LOOP, "on an algebraic loop"),
    ]
    .into_iter()
    .filter(|(c, _)| nodes.iter().any(|n| n.colour == Some(*c)))
    .collect();
    let (width, height) = (w + 2.0 * MARGIN, h + 2.0 * MARGIN + FONT * 2.0);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0}\" height=\"{:.0}\" \
         viewBox=\"0 0 {:.0} {:.0}\" font-family=\"sans-serif\" font-size=\"{FONT}\">",
        width.max(200.0),
        height,
        width.max(200.0),
        height
    );
    let _ = writeln!(out, "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>");
    let _ = writeln!(
        out,
        "<text class=\"title\" x=\"{MARGIN}\" y=\"{:.1}\" font-weight=\"bold\">{}</text>",
        MARGIN + 4.0,
        escape(&a.model.name)
    );
    if !shown.is_empty() {
        let spans: Vec<String> = shown
            .iter()
            .map(|(colour, what)| format!("<tspan fill=\"{colour}\">{what}</tspan>"))
            .collect();
        let _ = writeln!(
            out,
            "<text class=\"legend\" x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\">{}</text>",
            MARGIN + 16.0 + a.model.name.chars().count() as f64 * ADVANCE * 1.1,
            MARGIN + 4.0,
            spans.join("  ")
        );
    }
    // Bond numbers go where no label is: the nodes' first, then each number in turn.
    let mut taken = Taken::default();
    for (v, &size) in sizes.iter().enumerate() {
        taken.insert((at(v), size));
    }
    for (b, side) in bonds.iter().zip(side) {
        let (p, q) = (at(b.tail), at(b.head));
        // The k-th of n bonds between two nodes moves off the line between their centres.
        let offset = (side as f64 - (between[&pair(b)] - 1) as f64 / 2.0) * PARALLEL;
        let (from, to) = (at(pair(b).0), at(pair(b).1));
        let length = (to.0 - from.0).hypot(to.1 - from.1).max(1e-9);
        let (nx, ny) = (
            (to.1 - from.1) / length * offset,
            -(to.0 - from.0) / length * offset,
        );
        let (p, q) = ((p.0 + nx, p.1 + ny), (q.0 + nx, q.1 + ny));
        let (p, q) = (clip(p, q, sizes[b.tail]), clip(q, p, sizes[b.head]));
        let number = number_place(p, q, b.number, &mut taken);
        bond(
            &mut out,
            b,
            [&nodes[b.tail].name, &nodes[b.head].name],
            (p, q),
            number,
        );
    }
    for (v, n) in nodes.iter().enumerate() {
        node(&mut out, n, at(v), sizes[v]);
    }
    out.push_str("</svg>\n");
    out
}

/// The nodes and bonds to draw: the model's, with each component instance's folded into
/// one box unless `expand`.
fn view(a: &Analysis, expand: bool) -> (Vec<Drawn>, Vec<DrawnBond>) {
    let g = &a.model.graph;
    let (derivative, on_loops) = super::graph::marked(a);
    // The outermost instances, by the elements inside them (a port's junction has the
    // instance's name too, but is the model's).
    let instances: HashSet<&str> = g
        .nodes()
        .filter(|&n| g.node(n).instance.is_some())
        .filter_map(|n| g.node(n).name.split_once('.').map(|(i, _)| i))
        .collect();
    let mut nodes: Vec<Drawn> = Vec::new();
    let mut drawn_as: HashMap<NodeIndex, usize> = HashMap::new();
    let mut components: HashMap<&str, usize> = HashMap::new();
    for n in g.nodes() {
        let node = g.node(n);
        let colour = if derivative.contains(&n) {
            Some(DERIVATIVE)
        } else if on_loops.contains(&n) {
            Some(LOOP)
        } else {
            None
        };
        let instance = node
            .name
            .split_once('.')
            .map(|(i, _)| i)
            .filter(|i| instances.contains(i));
        if let (false, Some(instance)) = (expand, instance) {
            let index = *components.entry(instance).or_insert_with(|| {
                nodes.push(Drawn {
                    name: instance.to_string(),
                    label: instance.to_string(),
                    shape: Shape::Component,
                    colour: None,
                });
                nodes.len() - 1
            });
            if nodes[index].colour.is_none() {
                nodes[index].colour = colour;
            }
            drawn_as.insert(n, index);
            continue;
        }
        let (label, shape) = match node.junction() {
            Some(j) => (node.name.clone(), Shape::Junction(j.symbol())),
            None => (
                format!("{}: {}", node.kind_name(), node.name),
                Shape::Element,
            ),
        };
        nodes.push(Drawn {
            name: node.name.clone(),
            label,
            shape,
            colour,
        });
        drawn_as.insert(n, nodes.len() - 1);
    }
    let bonds = g
        .bonds()
        .into_iter()
        .filter_map(|b| {
            let tail = drawn_as[&g.node_at(b, End::Tail)];
            let head = drawn_as[&g.node_at(b, End::Head)];
            (tail != head).then(|| DrawnBond {
                tail,
                head,
                number: g.bond(b).number,
                stroke: a.causality.stroke(b).at,
            })
        })
        .collect();
    (nodes, bonds)
}

/// The two nodes a bond joins, in a fixed order.
fn pair(b: &DrawnBond) -> (usize, usize) {
    (b.tail.min(b.head), b.tail.max(b.head))
}

/// Where the line from `from` towards `to` leaves the box around `from` (with a little
/// air).
fn clip(from: (f64, f64), to: (f64, f64), size: (f64, f64)) -> (f64, f64) {
    let (dx, dy) = (to.0 - from.0, to.1 - from.1);
    let (hw, hh) = (size.0 / 2.0 + 3.0, size.1 / 2.0 + 3.0);
    let t = [hw / dx.abs(), hh / dy.abs()]
        .into_iter()
        .filter(|t| t.is_finite())
        .fold(1.0, f64::min);
    (from.0 + t * dx, from.1 + t * dy)
}

/// A rectangle: its centre and its size.
type Rect = ((f64, f64), (f64, f64));

pub(crate) fn overlap(((ax, ay), (aw, ah)): Rect, ((bx, by), (bw, bh)): Rect) -> bool {
    (ax - bx).abs() < (aw + bw) / 2.0 && (ay - by).abs() < (ah + bh) / 2.0
}

/// The labels placed so far, filed by the cells of a grid they cover, so that a new label
/// is checked against its neighbours only (against all of them, a chain of 10,000
/// masses took 6 s to draw).
#[derive(Default)]
struct Taken {
    rects: Vec<Rect>,
    cells: HashMap<(i64, i64), Vec<usize>>,
}

impl Taken {
    /// The side of a cell: a few labels' size.
    const CELL: f64 = 64.0;

    /// The cells a rectangle covers; none when it is not finite.
    fn cells(((x, y), (w, h)): Rect) -> impl Iterator<Item = (i64, i64)> {
        let finite = [x, y, w, h].iter().all(|v| v.is_finite());
        let span = |c: f64, size: f64| {
            let cell = |v: f64| (v / Self::CELL).floor() as i64;
            let (low, high) = (cell(c - size / 2.0), cell(c + size / 2.0));
            // Empty when not finite.
            (low..=high).filter(move |_| finite)
        };
        let rows = span(y, h);
        span(x, w).flat_map(move |i| rows.clone().map(move |j| (i, j)))
    }

    fn insert(&mut self, r: Rect) {
        let k = self.rects.len();
        self.rects.push(r);
        for c in Self::cells(r) {
            self.cells.entry(c).or_default().push(k);
        }
    }

    fn overlaps(&self, r: Rect) -> bool {
        self.near(r).any(|k| overlap(self.rects[k], r))
    }

    /// The labels filed in the cells `r` covers (one may come more than once).
    fn near(&self, r: Rect) -> impl Iterator<Item = usize> + '_ {
        Self::cells(r).flat_map(|c| self.cells.get(&c).into_iter().flatten().copied())
    }
}

/// Where a bond's number goes: beside the bond's middle, else nearer one end, on either
/// side, the first place clear of every label placed so far.
fn number_place(p: (f64, f64), q: (f64, f64), number: u32, taken: &mut Taken) -> (f64, f64) {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let length = dx.hypot(dy).max(1e-9);
    let (nx, ny) = (dy / length, -dx / length);
    let size = (number.to_string().len() as f64 * 7.0 + 2.0, 12.0);
    let candidates = [0.5, 0.35, 0.65, 0.2, 0.8].into_iter().flat_map(|along| {
        [9.0, -9.0, 16.0, -16.0]
            .into_iter()
            .map(move |away| (p.0 + along * dx + away * nx, p.1 + along * dy + away * ny))
    });
    let mut first = None;
    for c in candidates {
        first.get_or_insert(c);
        if !taken.overlaps((c, size)) {
            taken.insert((c, size));
            return c;
        }
    }
    let c = first.unwrap_or(p);
    taken.insert((c, size));
    c
}

/// A bond from `p` to `q` between the nodes `names`, its number at `mid`.
fn bond(
    out: &mut String,
    b: &DrawnBond,
    names: [&str; 2],
    (p, q): ((f64, f64), (f64, f64)),
    mid: (f64, f64),
) {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let length = dx.hypot(dy).max(1e-9);
    let (ux, uy) = (dx / length, dy / length);
    // The normal on the half-arrow's side: above a bond drawn left to right.
    let (nx, ny) = (uy, -ux);
    let barb = (q.0 - 10.0 * ux + 7.0 * nx, q.1 - 10.0 * uy + 7.0 * ny);
    let bar = match b.stroke {
        End::Head => q,
        End::Tail => p,
    };
    let _ = writeln!(
        out,
        "<g class=\"bond\" data-bond=\"{n}\" data-tail=\"{}\" data-head=\"{}\" stroke=\"black\" stroke-width=\"1.3\" fill=\"none\">\
         <path class=\"power\" d=\"M{:.1},{:.1} L{:.1},{:.1}\"/>\
         <path class=\"half-arrow\" d=\"M{:.1},{:.1} L{:.1},{:.1}\"/>\
         <path class=\"stroke\" data-end=\"{end}\" d=\"M{:.1},{:.1} L{:.1},{:.1}\"/>\
         <text class=\"bond-number\" x=\"{:.1}\" y=\"{:.1}\" stroke=\"none\" fill=\"#555\" \
         font-size=\"11\" text-anchor=\"middle\" dominant-baseline=\"central\">{n}</text></g>",
        escape(names[0]),
        escape(names[1]),
        p.0,
        p.1,
        q.0,
        q.1,
        q.0,
        q.1,
        barb.0,
        barb.1,
        bar.0 + 6.0 * nx,
        bar.1 + 6.0 * ny,
        bar.0 - 6.0 * nx,
        bar.1 - 6.0 * ny,
        mid.0,
        mid.1,
        n = b.number,
        end = match b.stroke {
            End::Head => "head",
            End::Tail => "tail",
        },
    );
}

fn node(out: &mut String, n: &Drawn, (x, y): (f64, f64), (w, h): (f64, f64)) {
    let fill = n.colour.unwrap_or("black");
    let label = escape(&n.label);
    let name = escape(&n.name);
    let text = |out: &mut String, class: &str, y: f64, size: f64, body: &str| {
        let _ = writeln!(
            out,
            "<text class=\"{class}\" data-name=\"{name}\" x=\"{x:.1}\" y=\"{y:.1}\" font-size=\"{size}\" \
             fill=\"{fill}\" text-anchor=\"middle\" dominant-baseline=\"central\">{body}</text>"
        );
    };
    match &n.shape {
        Shape::Element => text(out, "element", y, FONT, &label),
        Shape::Junction(symbol) => {
            text(out, "junction", y - FONT / 2.0 - 1.0, FONT + 3.0, symbol);
            text(
                out,
                "junction-name",
                y + FONT / 2.0 + 3.0,
                FONT - 3.0,
                &label,
            );
        }
        Shape::Component => {
            let _ = writeln!(
                out,
                "<rect class=\"component-box\" x=\"{:.1}\" y=\"{:.1}\" width=\"{w:.1}\" \
                 height=\"{h:.1}\" rx=\"4\" fill=\"#f4f6fb\" stroke=\"#4a6fa5\"/>",
                x - w / 2.0,
                y - h / 2.0
            );
            text(out, "component", y, FONT, &label);
        }
    }
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Labels all along a long chain: a new one is checked against the few it could
    /// touch, not against every one placed before it (which made drawing quadratic), and
    /// what overlaps is still found. A rectangle that is not finite covers no cell.
    #[test]
    fn a_label_is_checked_against_its_neighbours_only() {
        let mut taken = Taken::default();
        let size = (30.0, 12.0);
        for k in 0..20_000 {
            let r = ((k as f64 * 40.0, 100.0), size);
            assert!(taken.near(r).count() <= 8, "label {k}");
            assert!(!taken.overlaps(r));
            taken.insert(r);
        }
        assert!(taken.overlaps(((400.0 + 20.0, 100.0 + 6.0), size)));
        assert!(!taken.overlaps(((400.0, 120.0), size)));
        assert_eq!(Taken::cells(((f64::INFINITY, 0.0), size)).count(), 0);
        assert_eq!(Taken::cells(((f64::NAN, 0.0), size)).count(), 0);
    }
}
