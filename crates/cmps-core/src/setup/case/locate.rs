//! Where a key path of [`Problem`](super::Problem) is written in the case file: its line, from
//! the spans of toml's own document parser (`toml::de::DeTable`), not from a text search.

use toml::de::{DeTable, DeValue};

/// The 1-based line of `key` (a path as the validator names it: `fluid.region[0].max`,
/// `wall[1].polyline[2]`, `time.end`) in the TOML `text`. A key not written in the file (a
/// default) gives the line of its nearest written ancestor (`fluid.region[0]` for a problem of
/// the whole region); `None` if not even the first segment is there, or the text is not TOML.
pub fn key_line(text: &str, key: &str) -> Option<usize> {
    let document = DeTable::parse(text).ok()?;
    let mut table: &DeTable<'_> = document.get_ref();
    let mut found: Option<usize> = None;
    let mut segments = key.split('.').peekable();
    while let Some(segment) = segments.next() {
        let Some((name, indices)) = split_indices(segment) else { break };
        let Some((name_span, mut value)) = table.iter().find(|(k, _)| k.get_ref() == name).map(|(k, v)| (k.span(), v)) else {
            break;
        };
        found = Some(name_span.start);
        for index in indices {
            let DeValue::Array(items) = value.get_ref() else { return found.map(|at| line_of(text, at)) };
            let Some(item) = items.get(index) else { return found.map(|at| line_of(text, at)) };
            // An inline array item has its own span; an item of an array of tables ([[wall]])
            // spans its header.
            found = Some(item.span().start);
            value = item;
        }
        match value.get_ref() {
            DeValue::Table(inner) if segments.peek().is_some() => table = inner,
            _ => break,
        }
    }
    found.map(|at| line_of(text, at))
}

/// `polyline[2][0]` → (`polyline`, [2, 0]); `None` if an index is not a number.
fn split_indices(segment: &str) -> Option<(&str, Vec<usize>)> {
    let Some(open) = segment.find('[') else { return Some((segment, Vec::new())) };
    let indices = segment[open..]
        .split('[')
        .skip(1)
        .map(|part| part.trim_end_matches(']').parse::<usize>().ok())
        .collect::<Option<Vec<usize>>>()?;
    Some((&segment[..open], indices))
}

fn line_of(text: &str, byte: usize) -> usize {
    text.as_bytes()[..byte.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "schema_version = 1\n\
        [particles]\n\
        spacing = -1.0\n\
        [fluid]\n\
        [[fluid.region]]\n\
        shape = \"box\"\n\
        min = [0.0, 0.0]\n\
        [[fluid.region]]\n\
        shape = \"circle\"\n\
        center = [\n  0.5,\n  0.5,\n]\n\
        [[wall]]\n\
        polyline = [[0.0, 0.5],\n  [0.0, 0.0]]\n";

    #[test]
    fn keys_tables_and_array_items_find_their_lines() {
        assert_eq!(key_line(TEXT, "particles.spacing"), Some(3));
        assert_eq!(key_line(TEXT, "fluid.region[0].min"), Some(7));
        assert_eq!(key_line(TEXT, "fluid.region[1].center"), Some(10));
        assert_eq!(key_line(TEXT, "wall[0].polyline[1]"), Some(16));
    }

    #[test]
    fn defaults_fall_back_to_the_nearest_written_ancestor() {
        assert_eq!(key_line(TEXT, "fluid.region[1].radius"), key_line(TEXT, "fluid.region[1]"));
        assert!(key_line(TEXT, "fluid.region[1]").is_some_and(|line| (8..=9).contains(&line)));
        assert_eq!(key_line(TEXT, "particles.missing"), Some(2));
        assert_eq!(key_line(TEXT, "time.end"), None);
        assert_eq!(key_line("not toml [", "time.end"), None);
    }
}
