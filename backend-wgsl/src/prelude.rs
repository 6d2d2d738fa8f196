//! The prelude's functions, emitted with a shader only where it calls them.

use std::collections::BTreeSet;

const PRELUDE: &str = include_str!("prelude.wgsl");

/// One definition of the prelude: its name and its text (with the comment above it).
struct Item {
    name: &'static str,
    text: &'static str,
}

fn items() -> Vec<Item> {
    PRELUDE
        .split("\n\n")
        .filter_map(|text| {
            let def = text.lines().find(|l| l.starts_with("fn ") || l.starts_with("struct "))?;
            let name = identifiers(def).nth(1)?;
            Some(Item { name, text: text.trim_end() })
        })
        .collect()
}

fn identifiers(text: &str) -> impl Iterator<Item = &str> {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).filter(|w| !w.is_empty())
}

/// The prelude's definitions that `body` calls, with those they call, in the prelude's
/// order.
pub fn needed(body: &str) -> String {
    let items = items();
    let mut used: BTreeSet<&str> = identifiers(body).collect();
    loop {
        let before = used.len();
        let called: Vec<&str> =
            items.iter().filter(|i| used.contains(i.name)).flat_map(|i| identifiers(i.text)).collect();
        used.extend(called);
        if used.len() == before {
            break;
        }
    }
    let mut out = String::new();
    for item in items.iter().filter(|i| used.contains(i.name)) {
        out.push_str(item.text);
        out.push_str("\n\n");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_function_is_an_item() {
        let names: Vec<&str> = items().iter().map(|i| i.name).collect();
        assert_eq!(names.len(), PRELUDE.matches("\nfn ").count() + 1, "{names:?}");
        assert_eq!(names[0], "W");
        assert!(names.contains(&"div_sat") && names.contains(&"isqrt64"));
    }

    /// Items are split at blank lines: a blank line inside a function would cut it.
    #[test]
    fn every_item_is_whole() {
        for item in items() {
            assert_eq!(item.text.matches('{').count(), item.text.matches('}').count(), "{}", item.text);
            assert!(item.text.ends_with('}'), "{}", item.text);
        }
    }

    #[test]
    fn dependencies_come_along_in_order() {
        let text = needed("let v1 = w_mul_ii(v0, v0);");
        let at = |name: &str| text.find(&format!("fn {name}(")).unwrap_or_else(|| panic!("{name} missing"));
        assert!(text.starts_with("// A 64-bit") && at("mul_uu") < at("w_mul_ii"));
        assert!(!text.contains("fn div_sat("));
        assert_eq!(needed("let v0 = 1i;"), "");
    }
}
