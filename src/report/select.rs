//! Which columns of a run a user asked for: names and patterns (`cable.*`, `*.q`,
//! `m?.p`), in the order of the run; `+` joins columns into one panel of a plot
//! (`Q4+Q9`).

use crate::diagnostics::{closest, code, listing, Diagnostic};

/// The indices of `names` that some pattern matches, in their order; a pattern that
/// matches nothing is a usage error naming the closest column.
pub fn select_columns(names: &[String], patterns: &[String]) -> Result<Vec<usize>, Diagnostic> {
    let patterns: Vec<&str> = items(patterns)
        .flat_map(|i| i.split('+'))
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .collect();
    if patterns.is_empty() {
        return Ok((0..names.len()).collect());
    }
    if let Some(p) = patterns
        .iter()
        .find(|p| !names.iter().any(|n| matches(p, n)))
    {
        let hint = match closest(p, names.iter().map(String::as_str)) {
            Some(c) => format!("did you mean `{c}`? `*` matches any characters, `?` one"),
            None => format!("the columns are {}", listing(names)),
        };
        return Err(
            Diagnostic::error(code::USAGE, format!("`{p}` matches no column of the run"))
                .help(hint),
        );
    }
    Ok((0..names.len())
        .filter(|&i| patterns.iter().any(|p| matches(p, &names[i])))
        .collect())
}

/// The items of `--vars`: separated by commas, or given one by one.
fn items(patterns: &[String]) -> impl Iterator<Item = &str> {
    patterns
        .iter()
        .flat_map(|p| p.split(','))
        .map(str::trim)
        .filter(|p| !p.is_empty())
}

/// The panels of a plot of `names`, each a list of indices: an item joined with `+`
/// (`Q4+Q9`, `cable.*+pendant.q`) is one panel of every column it matches, any other item
/// a panel for each. Without items, a panel for each column. Call it on the columns
/// [`select_columns`] chose, so that every item matches.
pub fn select_panels(names: &[String], patterns: &[String]) -> Vec<Vec<usize>> {
    let mut panels = Vec::new();
    for item in items(patterns) {
        let parts: Vec<&str> = item
            .split('+')
            .map(str::trim)
            .filter(|p| !p.is_empty())
            .collect();
        let matched = (0..names.len()).filter(|&i| parts.iter().any(|p| matches(p, &names[i])));
        if item.contains('+') {
            let panel: Vec<usize> = matched.collect();
            if !panel.is_empty() {
                panels.push(panel);
            }
        } else {
            panels.extend(matched.map(|i| vec![i]));
        }
    }
    if panels.is_empty() {
        panels = (0..names.len()).map(|i| vec![i]).collect();
    }
    panels
}

/// Whether `name` matches `pattern`, where `*` stands for any characters and `?` for one.
fn matches(pattern: &str, name: &str) -> bool {
    let (p, n): (Vec<char>, Vec<char>) = (pattern.chars().collect(), name.chars().collect());
    // The classic two-pointer match, backtracking to the last `*`.
    let (mut i, mut j, mut star, mut mark) = (0, 0, None, 0);
    while j < n.len() {
        if i < p.len() && (p[i] == '?' || p[i] == n[j]) {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some(i);
            mark = j;
            i += 1;
        } else if let Some(s) = star {
            i = s + 1;
            mark += 1;
            j = mark;
        } else {
            return false;
        }
    }
    p[i..].iter().all(|&c| c == '*')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_match_as_a_shell_would() {
        for (p, n, yes) in [
            ("cable.*", "cable.e1", true),
            ("cable.*", "cable", false),
            ("*.q", "spring.q", true),
            ("*.q", "spring.p", false),
            ("m?.p", "m1.p", true),
            ("m?.p", "m10.p", false),
            ("*a*b*", "xaxxbx", true),
            ("*a*b", "xaxxbx", false),
            ("E4", "E4", true),
            ("", "", true),
        ] {
            assert_eq!(matches(p, n), yes, "{p} against {n}");
        }
    }

    #[test]
    fn a_pattern_that_matches_nothing_is_refused() {
        let names: Vec<String> = ["m1.p", "m2.p", "spring.q"].map(String::from).to_vec();
        assert_eq!(
            select_columns(&names, &["*.p".into()]).ok(),
            Some(vec![0, 1])
        );
        assert_eq!(
            select_columns(&names, &["spring.q,m2.p".into()]).ok(),
            Some(vec![1, 2])
        );
        assert_eq!(select_columns(&names, &[]).ok(), Some(vec![0, 1, 2]));
        assert_eq!(
            select_columns(&names, &["spring.q+m1.p".into()]).ok(),
            Some(vec![0, 2])
        );
        let d = select_columns(&names, &["spring.x".into()]).expect_err("no such column");
        assert!(d.help.as_deref().unwrap_or("").contains("spring.q"));
    }

    #[test]
    fn plus_joins_columns_into_one_panel() {
        let names: Vec<String> = ["m1.p", "m2.p", "spring.q"].map(String::from).to_vec();
        assert_eq!(select_panels(&names, &[]), [vec![0], vec![1], vec![2]]);
        assert_eq!(select_panels(&names, &["*.p".into()]), [vec![0], vec![1]]);
        assert_eq!(
            select_panels(&names, &["spring.q".into(), "*.p+".into()]),
            [vec![2], vec![0, 1]]
        );
        assert_eq!(
            select_panels(&names, &["m2.p+spring.q,m1.p".into()]),
            [vec![1, 2], vec![0]]
        );
    }
}
