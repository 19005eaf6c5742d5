//! Rendering a tree as an indented text outline (`mecha10 behavior show`).

/// Renders pre-order `(depth, label)` lines under a title as a box-drawn outline:
///
/// ```text
/// explore
/// └─ selector
///    ├─ sequence
///    │  ├─ sensor_check {...}
///    │  └─ move {...}
///    └─ wander {...}
/// ```
pub(crate) fn render(title: &str, description: Option<&str>, lines: &[(usize, String)]) -> String {
    let mut out = String::from(title);
    if let Some(description) = description.filter(|d| !d.is_empty()) {
        out.push_str(" — ");
        out.push_str(description);
    }
    out.push('\n');
    // `open[d]`: whether the ancestor at depth `d` has siblings still to come.
    let mut open: Vec<bool> = Vec::new();
    for (i, (depth, label)) in lines.iter().enumerate() {
        let depth = *depth;
        let last = lines[i + 1..]
            .iter()
            .find(|(d, _)| *d <= depth)
            .is_none_or(|(d, _)| *d < depth);
        open.truncate(depth);
        for &more in &open {
            out.push_str(if more { "│  " } else { "   " });
        }
        out.push_str(if last { "└─ " } else { "├─ " });
        out.push_str(label);
        out.push('\n');
        open.push(!last);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::render;

    #[test]
    fn outline_draws_branches_and_last_children() {
        let lines = vec![
            (0, "selector".to_owned()),
            (1, "sequence".to_owned()),
            (2, "a".to_owned()),
            (2, "b".to_owned()),
            (1, "c".to_owned()),
        ];
        let expected = "t\n└─ selector\n   ├─ sequence\n   │  ├─ a\n   │  └─ b\n   └─ c\n";
        assert_eq!(render("t", None, &lines), expected);
    }
}
