//! One report, two renderings: a stage writes its report once, through [`Markup`], and gets
//! plain text (a terminal, `report.txt`) from [`Text`] or markdown (the `.md` files) from
//! [`Markdown`], instead of writing the same report twice.

use super::table::Table;

/// Where a report is written: the calls are the same for every rendering.
pub trait Markup {
    /// A heading; level 1 is the report's title.
    fn heading(&mut self, level: usize, text: &str);
    /// A paragraph.
    fn para(&mut self, text: &str);
    /// A table.
    fn table(&mut self, t: &Table);
    /// A block that is already markdown (a parts list), shown as it is in both renderings.
    fn block(&mut self, markdown: &str);
    /// A bulleted list.
    fn items(&mut self, items: &[String]);
}

/// Blocks separated by blank lines, with nothing trailing.
#[derive(Debug, Default)]
struct Blocks(String);

impl Blocks {
    fn push(&mut self, block: &str) {
        if !self.0.is_empty() {
            self.0.push('\n');
        }
        self.0.push_str(block.trim_end_matches('\n'));
        self.0.push('\n');
    }
}

/// Plain text: the title as a line of its own, `== heading ==`, `-- heading --`, tables
/// aligned in columns.
#[derive(Debug, Default)]
pub struct Text(Blocks);

impl Text {
    /// The text written.
    pub fn finish(self) -> String {
        self.0 .0
    }
}

impl Markup for Text {
    fn heading(&mut self, level: usize, text: &str) {
        self.0.push(&match level {
            1 => text.to_string(),
            2 => format!("== {text} =="),
            _ => format!("-- {text} --"),
        });
    }
    fn para(&mut self, text: &str) {
        self.0.push(text);
    }
    fn table(&mut self, t: &Table) {
        self.0.push(&t.render());
    }
    fn block(&mut self, markdown: &str) {
        self.0.push(markdown);
    }
    fn items(&mut self, items: &[String]) {
        self.0.push(&bullets(items));
    }
}

/// GitHub-flavoured markdown.
#[derive(Debug, Default)]
pub struct Markdown(Blocks);

impl Markdown {
    /// The markdown written.
    pub fn finish(self) -> String {
        self.0 .0
    }
}

impl Markup for Markdown {
    fn heading(&mut self, level: usize, text: &str) {
        self.0
            .push(&format!("{} {text}", "#".repeat(level.clamp(1, 6))));
    }
    fn para(&mut self, text: &str) {
        self.0.push(text);
    }
    fn table(&mut self, t: &Table) {
        self.0.push(&t.to_markdown());
    }
    fn block(&mut self, markdown: &str) {
        self.0.push(markdown);
    }
    fn items(&mut self, items: &[String]) {
        self.0.push(&bullets(items));
    }
}

fn bullets(items: &[String]) -> String {
    items.iter().map(|i| format!("- {i}\n")).collect()
}

#[cfg(test)]
mod tests {
    #[allow(unused_imports)]
    use super::*;

    /// The module by example.
    #[test]
    fn example_module() {
        use crate::view::markup::{Markdown, Markup, Text};
        use crate::view::Table;
        fn report(out: &mut dyn Markup) {
            out.heading(1, "Trains");
            out.para("Two of them.");
            let mut t = Table::new(&["name", "t s"]).right_align(1);
            t.row(["pvc", "5.45"]);
            out.table(&t);
        }
        let (mut text, mut md) = (Text::default(), Markdown::default());
        report(&mut text);
        report(&mut md);
        assert_eq!(
            text.finish(),
            "Trains\n\nTwo of them.\n\nname   t s\npvc   5.45\n"
        );
        assert_eq!(
            md.finish(),
            "# Trains\n\nTwo of them.\n\n| name | t s |\n|---|---:|\n| pvc | 5.45 |\n"
        );
    }
}
