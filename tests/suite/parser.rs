//! The parser over every construct of the language.

use bgl::source::Sources;
use bgl::syntax::ast::{self, ExprKind, JunctionKind, Statement};
use bgl::syntax::{parse_expr, parse_file};

fn parse(text: &str) -> ast::Model {
    let mut sources = Sources::new();
    let file = sources.add("test.bgl", text);
    let mut f = parse_file(&sources, file)
        .unwrap_or_else(|d| panic!("{}", bgl::diagnostics::render(&d, &sources, false)));
    assert_eq!(f.models.len(), 1);
    f.models.remove(0)
}

/// An expression in fully parenthesised prefix form, to check precedence.
fn shape(text: &str) -> String {
    let mut sources = Sources::new();
    let file = sources.add("e", text);
    let e = parse_expr(&sources, file).unwrap_or_else(|d| panic!("{d:?}"));
    fn go(e: &ast::Expr) -> String {
        match &e.kind {
            ExprKind::Number(v) => format!("{v}"),
            ExprKind::Name(p) => ast::dotted(p),
            ExprKind::Neg(x) => format!("(neg {})", go(x)),
            ExprKind::Binary(op, a, b) => {
                let op = op.text();
                format!("({op} {} {})", go(a), go(b))
            }
            ExprKind::Call(f, args) => format!(
                "({} {})",
                f.name,
                args.iter().map(go).collect::<Vec<_>>().join(" ")
            ),
            ExprKind::Not(x) => format!("(not {})", go(x)),
            ExprKind::If(c, a, b) => format!("(if {} {} {})", go(c), go(a), go(b)),
            ExprKind::BondVar(n, v) => format!("bond[{n}].{}", v.name),
        }
    }
    go(&e)
}

#[test]
fn model_header_doc_and_end() {
    let m = parse("model A \"the doc\" end A;");
    assert_eq!(m.name.name, "A");
    assert_eq!(m.doc.map(|d| d.text), Some("the doc".to_string()));
    assert_eq!(m.end_name.name, "A");
    assert!(m.statements.is_empty());
}

#[test]
fn parameters_several_per_declaration_with_docs() {
    let m = parse("model A parameter Real a = 1 \"first\", b = 2*a; parameter Real c = -3; end A;");
    let Statement::Parameters(ps) = &m.statements[0] else {
        panic!("{:?}", m.statements[0])
    };
    assert_eq!(ps.len(), 2);
    assert_eq!(ps[0].name.name, "a");
    assert_eq!(ps[0].doc.as_ref().map(|d| d.text.as_str()), Some("first"));
    assert_eq!(ps[1].name.name, "b");
    assert!(ps[1].doc.is_none());
    assert!(matches!(m.statements[1], Statement::Parameters(ref p) if p[0].name.name == "c"));
}

#[test]
fn element_declarations_with_arguments_docs_and_qualified_types() {
    let m = parse(
        "model A C C2(C = 1/k2) \"tyre\"; Mechanical.Mass wheel(m = 20, g = 9.81); R r; end A;",
    );
    let els: Vec<&ast::ElementDecl> = m
        .statements
        .iter()
        .map(|s| match s {
            Statement::Element(e) => e,
            other => panic!("{other:?}"),
        })
        .collect();
    assert_eq!(ast::dotted(&els[0].type_name), "C");
    assert_eq!(els[0].name.name, "C2");
    assert_eq!(els[0].args[0].name.name, "C");
    assert_eq!(els[0].doc.as_ref().map(|d| d.text.as_str()), Some("tyre"));
    assert_eq!(ast::dotted(&els[1].type_name), "Mechanical.Mass");
    assert_eq!(els[1].args.len(), 2);
    assert!(els[2].args.is_empty());
}

#[test]
fn several_instances_and_states_in_one_declaration() {
    let text = "model A Mechanical.Mass m1(m = 1) \"left\", m2(m = 2), m3; state Real x(start = 1), y; end A;";
    let m = parse(text);
    let els: Vec<&ast::ElementDecl> = m
        .statements
        .iter()
        .filter_map(|s| match s {
            Statement::Element(e) => Some(e),
            _ => None,
        })
        .collect();
    let names: Vec<&str> = els.iter().map(|e| e.name.name.as_str()).collect();
    assert_eq!(names, ["m1", "m2", "m3"]);
    assert!(els
        .iter()
        .all(|e| ast::dotted(&e.type_name) == "Mechanical.Mass"));
    assert_eq!(els[0].doc.as_ref().map(|d| d.text.as_str()), Some("left"));
    assert_eq!(els[1].args[0].name.name, "m");
    assert!(els[2].args.is_empty());
    // The first's span starts at the type; the others' cover themselves.
    let text_of = |e: &ast::ElementDecl| &text[e.span.start as usize..e.span.end as usize];
    assert_eq!(text_of(els[0]), "Mechanical.Mass m1(m = 1) \"left\"");
    assert_eq!(text_of(els[1]), "m2(m = 2)");
    let states: Vec<&str> = m
        .statements
        .iter()
        .filter_map(|s| match s {
            Statement::State(x) => Some(x.name.name.as_str()),
            _ => None,
        })
        .collect();
    assert_eq!(states, ["x", "y"]);
}

#[test]
fn junctions_several_names() {
    let m = parse("model A 0 tyre, susp; 1 wheel; end A;");
    let Statement::Junctions(j) = &m.statements[0] else {
        panic!()
    };
    assert_eq!(j.kind, JunctionKind::Zero);
    assert_eq!(
        j.names.iter().map(|n| n.name.as_str()).collect::<Vec<_>>(),
        ["tyre", "susp"]
    );
    let Statement::Junctions(j) = &m.statements[1] else {
        panic!()
    };
    assert_eq!(j.kind, JunctionKind::One);
}

#[test]
fn bonds_with_and_without_numbers() {
    let m = parse("model A bond 5: a -> b; bond b -> c.p; end A;");
    let Statement::Bond(b) = &m.statements[0] else {
        panic!()
    };
    assert_eq!(b.number.map(|(n, _)| n), Some(5));
    assert_eq!(ast::dotted(&b.from), "a");
    let Statement::Bond(b) = &m.statements[1] else {
        panic!()
    };
    assert!(b.number.is_none());
    assert_eq!(ast::dotted(&b.to), "c.p");
}

#[test]
fn experiment_settings() {
    let m = parse("model A experiment(stop = 10, interval = 0.01, tolerance = 1e-8); end A;");
    let Statement::Experiment(x) = &m.statements[0] else {
        panic!()
    };
    let names: Vec<&str> = x.args.iter().map(|a| a.name.name.as_str()).collect();
    assert_eq!(names, ["stop", "interval", "tolerance"]);
}

#[test]
fn comments_anywhere() {
    let m = parse("// line\nmodel /* inline */ A // after\n /* multi\n line */ 1 j; end A;");
    assert_eq!(m.statements.len(), 1);
}

#[test]
fn operator_precedence_and_associativity() {
    assert_eq!(shape("1 + 2*3"), "(+ 1 (* 2 3))");
    assert_eq!(shape("1 - 2 - 3"), "(- (- 1 2) 3)");
    assert_eq!(shape("a/b*c"), "(* (/ a b) c)");
    assert_eq!(shape("2^3^2"), "(^ 2 (^ 3 2))");
    assert_eq!(shape("-2^2"), "(neg (^ 2 2))");
    assert_eq!(shape("2^-1"), "(^ 2 (neg 1))");
    assert_eq!(shape("-a*b"), "(* (neg a) b)");
    assert_eq!(shape("(1 + 2)*3"), "(* (+ 1 2) 3)");
    assert_eq!(shape("+a"), "a");
}

#[test]
fn numbers_names_and_calls() {
    assert_eq!(shape("1.5e-3"), "0.0015");
    assert_eq!(shape(".5"), "0.5");
    assert_eq!(shape("2E2"), "200");
    assert_eq!(shape("plane.p"), "plane.p");
    assert_eq!(shape("atan2(y, x + 1)"), "(atan2 y (+ x 1))");
    assert_eq!(
        shape("0.1*sin(2*pi*1.5*time)"),
        "(* 0.1 (sin (* (* (* 2 pi) 1.5) time)))"
    );
}

#[test]
fn conditions_logic_and_bond_variables() {
    assert_eq!(
        shape("if q > 0 then K1*q else 0"),
        "(if (> q 0) (* K1 q) 0)"
    );
    assert_eq!(
        shape("a < b and not c >= d or e == f"),
        "(or (and (< a b) (not (>= c d))) (== e f))"
    );
    assert_eq!(shape("x <> 1 + 2"), "(<> x (+ 1 2))");
    assert_eq!(
        shape("if a then if b then 1 else 2 else 3"),
        "(if a (if b 1 2) 3)"
    );
    assert_eq!(shape("bond[5].e * 2"), "(* bond[5].e 2)");
    assert_eq!(
        shape("interp(drag, y3) * f*abs(f)"),
        "(* (* (interp drag y3) f) (abs f))"
    );
}

#[test]
fn tables_outputs_states_derivatives_and_stops() {
    let m = parse(
        "model A table drag = [0, 1.0; 100, -1.4]; output Real theta = atan2(x, h) \"deg\"; \
         state Real x(start = 0); der(x) = plane.f; stop when plane.f < 0.1; end A;",
    );
    let Statement::Table(t) = &m.statements[0] else {
        panic!("{:?}", m.statements[0])
    };
    assert_eq!(
        (t.name.name.as_str(), t.rows.len(), t.rows[1].len()),
        ("drag", 2, 2)
    );
    let Statement::Output(o) = &m.statements[1] else {
        panic!()
    };
    assert_eq!(o.name.name, "theta");
    assert_eq!(o.doc.as_ref().map(|d| d.text.as_str()), Some("deg"));
    let Statement::State(s) = &m.statements[2] else {
        panic!()
    };
    assert_eq!(
        (s.name.name.as_str(), s.args[0].name.name.as_str()),
        ("x", "start")
    );
    let Statement::Der(d) = &m.statements[3] else {
        panic!()
    };
    assert_eq!(d.name.name, "x");
    assert!(matches!(m.statements[4], Statement::StopWhen(_)));
}

#[test]
fn components_packages_ports_imports_and_required_parameters() {
    let mut sources = Sources::new();
    let text = "package Parts component Pin \"doc\" parameter Real k; port a, b; 0 j; bond a -> j; bond j -> b; end Pin;
                package Deep component Leaf end Leaf; end Deep; end Parts;
                model Uses import Parts.*; import Parts.Deep.Leaf; Pin p(k = 2); end Uses;";
    let file = sources.add("c.bgl", text);
    let f = parse_file(&sources, file).unwrap_or_else(|d| panic!("{d:?}"));
    let names: Vec<&str> = f.components.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["Parts.Pin", "Parts.Deep.Leaf"]);
    let pin = &f.components[0].1;
    let Statement::Parameters(ps) = &pin.statements[0] else {
        panic!()
    };
    assert!(ps[0].value.is_none(), "a required parameter");
    assert!(
        matches!(&pin.statements[1], Statement::Ports(p) if p.names.len() == 2 && p.direction.is_none())
    );
    let model = &f.models[0];
    assert!(
        matches!(&model.statements[0], Statement::Import(i) if i.all && ast::dotted(&i.path) == "Parts")
    );
    assert!(
        matches!(&model.statements[1], Statement::Import(i) if !i.all && ast::dotted(&i.path) == "Parts.Deep.Leaf")
    );
}

#[test]
fn spans_cover_their_text() {
    let text = "model A parameter Real k = 2*m; end A;";
    let m = parse(text);
    let Statement::Parameters(ps) = &m.statements[0] else {
        panic!()
    };
    let span = ps[0].value.as_ref().expect("a value").span;
    assert_eq!(&text[span.start as usize..span.end as usize], "2*m");
}

#[test]
fn the_design_example_parses() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/landing_gear.bgl"
    ))
    .expect("example");
    let m = parse(&text);
    let bonds = m
        .statements
        .iter()
        .filter(|s| matches!(s, Statement::Bond(_)))
        .count();
    assert_eq!(bonds, 12);
}

#[test]
fn port_declarations_take_an_optional_power_direction() {
    let mut sources = Sources::new();
    let text = "component P port in a, b; port out c; port d; end P; model M end M;";
    let file = sources.add("p.bgl", text);
    let f = parse_file(&sources, file).unwrap_or_else(|d| panic!("{d:?}"));
    let ports: Vec<(Option<String>, Vec<String>)> = f.components[0]
        .1
        .statements
        .iter()
        .filter_map(|s| match s {
            Statement::Ports(p) => Some((
                p.direction.as_ref().map(|d| d.name.clone()),
                p.names.iter().map(|n| n.name.clone()).collect(),
            )),
            _ => None,
        })
        .collect();
    let owned = |d: Option<&str>, n: &[&str]| {
        (
            d.map(String::from),
            n.iter().map(|s| s.to_string()).collect(),
        )
    };
    assert_eq!(
        ports,
        [
            owned(Some("in"), &["a", "b"]),
            owned(Some("out"), &["c"]),
            owned(None, &["d"])
        ]
    );
}
