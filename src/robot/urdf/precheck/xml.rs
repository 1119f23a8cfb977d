//! A small XML reader: just enough to locate URDF elements, read their
//! attributes and find the ones to drop before urdf-rs parses the text. It
//! never recurses, and it refuses nesting deeper than [`xml::MAX_DEPTH`].

use crate::problem::{Problem, problem};
use std::ops::Range;

/// Elements nested deeper than this are refused (urdf-rs recurses on the
/// nesting and would overflow the stack; URDFs nest about 5 deep).
pub(in crate::robot::urdf) const MAX_DEPTH: usize = 64;
/// Most attributes one element may carry (URDF elements have a handful;
/// the duplicate check is linear in them).
pub(in crate::robot::urdf) const MAX_ATTRIBUTES: usize = 64;

/// An element of the document.
#[derive(Debug)]
pub(in crate::robot::urdf) struct Element<'t> {
    /// Its name as written (`link`, `xacro:property`).
    pub(in crate::robot::urdf) name: &'t str,
    /// Its attributes in order, values with the XML entities decoded.
    pub(in crate::robot::urdf) attributes: Vec<(&'t str, String)>,
    /// The 1-based line of its start tag.
    pub(in crate::robot::urdf) line: usize,
    /// Its child elements in order.
    pub(in crate::robot::urdf) children: Vec<Element<'t>>,
    /// Its bytes in the text, from `<` to the end of its end tag.
    pub(in crate::robot::urdf) span: Range<usize>,
    /// The line of the first text (not white space; CDATA included) directly inside it.
    pub(in crate::robot::urdf) text_line: Option<usize>,
}

impl<'t> Element<'t> {
    /// The value of an attribute.
    pub(in crate::robot::urdf) fn attribute(&self, name: &str) -> Option<&str> {
        self.attributes
            .iter()
            .find(|(key, _)| *key == name)
            .map(|(_, value)| value.as_str())
    }

    /// The child elements called `name`.
    pub(in crate::robot::urdf) fn children_named<'s, 'n>(
        &'s self,
        name: &'n str,
    ) -> impl Iterator<Item = &'s Element<'t>> {
        self.children.iter().filter(move |child| child.name == name)
    }
}

/// Byte offsets → 1-based lines.
struct Lines(Vec<usize>);

impl Lines {
    fn new(text: &str) -> Self {
        Lines(
            text.bytes()
                .enumerate()
                .filter(|(_, byte)| *byte == b'\n')
                .map(|(offset, _)| offset)
                .collect(),
        )
    }

    fn of(&self, offset: usize) -> usize {
        self.0.partition_point(|&newline| newline < offset) + 1
    }
}

fn find(bytes: &[u8], from: usize, needle: &[u8]) -> Option<usize> {
    bytes
        .get(from..)?
        .windows(needle.len())
        .position(|window| window == needle)
        .map(|offset| offset + from)
}

fn is_delimiter(byte: u8) -> bool {
    byte.is_ascii_whitespace() || matches!(byte, b'>' | b'/' | b'<' | b'"' | b'\'' | b'=')
}

/// Whether `name` is an XML name (simplified: non-ASCII characters are allowed anywhere).
fn is_name(name: &str) -> bool {
    let mut chars = name.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_' || c == ':' || !c.is_ascii())
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | ':' | '-' | '.') || !c.is_ascii())
}

fn skip_whitespace(bytes: &[u8], mut at: usize) -> usize {
    while bytes.get(at).is_some_and(u8::is_ascii_whitespace) {
        at += 1;
    }
    at
}

/// The offset after the `>` that ends a `<!…>` declaration (quotes and `[…]` skipped).
fn declaration_end(bytes: &[u8], from: usize) -> Option<usize> {
    let mut quote = None;
    let mut depth = 0usize;
    for (offset, &byte) in bytes.iter().enumerate().skip(from) {
        match quote {
            Some(q) if byte == q => quote = None,
            Some(_) => {}
            None => match byte {
                b'"' | b'\'' => quote = Some(byte),
                b'[' => depth += 1,
                b']' => depth = depth.saturating_sub(1),
                b'>' if depth == 0 => return Some(offset + 1),
                _ => {}
            },
        }
    }
    None
}

/// Decodes the five XML entities and character references; anything else
/// is kept as written (urdf-rs's XML parser then says what is wrong).
fn decode(raw: &str) -> String {
    if !raw.contains('&') {
        return raw.to_string();
    }
    let mut out = String::with_capacity(raw.len());
    let mut rest = raw;
    while let Some(amp) = rest.find('&') {
        out.push_str(&rest[..amp]);
        rest = &rest[amp..];
        let decoded = rest.get(1..).and_then(|after| {
            let semi = after.find(';').filter(|&semi| semi <= 10)?;
            let c = match &after[..semi] {
                "lt" => '<',
                "gt" => '>',
                "amp" => '&',
                "quot" => '"',
                "apos" => '\'',
                reference => {
                    let number = reference.strip_prefix('#')?;
                    let code = match number.strip_prefix(['x', 'X']) {
                        Some(hex) => u32::from_str_radix(hex, 16).ok()?,
                        None => number.parse().ok()?,
                    };
                    char::from_u32(code)?
                }
            };
            Some((c, semi + 2))
        });
        match decoded {
            Some((c, length)) => {
                out.push(c);
                rest = &rest[length..];
            }
            None => {
                out.push('&');
                rest = &rest[1..];
            }
        }
    }
    out.push_str(rest);
    out
}

/// Reads the start tag at `lt`: the element, whether it closed itself
/// (`/>`), and the offset after the tag. The error is a message.
fn start_tag(text: &str, lt: usize, line: usize) -> Result<(Element<'_>, bool, usize), String> {
    let bytes = text.as_bytes();
    let name_end = (lt + 1..bytes.len())
        .find(|&at| is_delimiter(bytes[at]))
        .unwrap_or(bytes.len());
    let name = &text[lt + 1..name_end];
    if name.is_empty() {
        return Err("'<' is not followed by an element name".to_string());
    }
    if !is_name(name) {
        return Err(format!("<{name}: not a valid element name"));
    }
    let mut element = Element {
        name,
        attributes: Vec::new(),
        line,
        children: Vec::new(),
        span: lt..lt,
        text_line: None,
    };
    let mut at = name_end;
    loop {
        at = skip_whitespace(bytes, at);
        match bytes.get(at) {
            None => return Err(format!("the start tag <{name}> is not closed (no '>')")),
            Some(b'>') => {
                element.span.end = at + 1;
                return Ok((element, false, at + 1));
            }
            Some(b'/') if bytes.get(at + 1) == Some(&b'>') => {
                element.span.end = at + 2;
                return Ok((element, true, at + 2));
            }
            Some(_) => {
                let start = at;
                while bytes.get(at).is_some_and(|&byte| !is_delimiter(byte)) {
                    at += 1;
                }
                let attribute = &text[start..at];
                if attribute.is_empty() {
                    let c = text[at..].chars().next().unwrap_or(' ');
                    return Err(format!("<{name}>: unexpected '{c}' in the start tag"));
                }
                if !is_name(attribute) {
                    return Err(format!("<{name}>: {attribute} is not a valid attribute name"));
                }
                at = skip_whitespace(bytes, at);
                if bytes.get(at) != Some(&b'=') {
                    return Err(format!(
                        "<{name}>: attribute {attribute} has no value (expected {attribute}=\"…\")"
                    ));
                }
                at = skip_whitespace(bytes, at + 1);
                let quote = match bytes.get(at) {
                    Some(&quote @ (b'"' | b'\'')) => quote,
                    _ => return Err(format!("<{name}>: the value of attribute {attribute} is not in quotes")),
                };
                let value_end = find(bytes, at + 1, &[quote])
                    .ok_or_else(|| format!("<{name}>: the value of attribute {attribute} is never closed"))?;
                if element.attributes.len() >= MAX_ATTRIBUTES {
                    return Err(format!(
                        "<{name}>: more than {MAX_ATTRIBUTES} attributes: not a URDF element"
                    ));
                }
                if element.attribute(attribute).is_some() {
                    return Err(format!("<{name}>: attribute {attribute} appears twice"));
                }
                element.attributes.push((attribute, decode(&text[at + 1..value_end])));
                at = value_end + 1;
            }
        }
    }
}

fn attach<'t>(element: Element<'t>, open: &mut [Element<'t>], root: &mut Option<Element<'t>>) {
    match open.last_mut() {
        Some(parent) => parent.children.push(element),
        None => *root = Some(element),
    }
}

/// Reads `text` into its root element. The error is a message starting
/// `line N: `.
pub(in crate::robot::urdf) fn parse(text: &str) -> Result<Element<'_>, Problem> {
    let bytes = text.as_bytes();
    let lines = Lines::new(text);
    let at = |offset: usize, message: &str| problem!("line {}: {message}", lines.of(offset));
    let mut pos = if text.starts_with('\u{feff}') { 3 } else { 0 };
    let mut open: Vec<Element<'_>> = Vec::new();
    let mut root: Option<Element<'_>> = None;
    while pos < bytes.len() {
        let lt = find(bytes, pos, b"<").unwrap_or(bytes.len());
        if let Some(offset) = text[pos..lt].find(|c: char| !c.is_whitespace()) {
            match open.last_mut() {
                None => return Err(at(pos + offset, "text outside the root element")),
                Some(parent) => {
                    parent.text_line.get_or_insert(lines.of(pos + offset));
                }
            }
        }
        if lt == bytes.len() {
            break;
        }
        let rest = &bytes[lt..];
        if rest.starts_with(b"<!--") {
            pos = find(bytes, lt + 4, b"-->").ok_or_else(|| at(lt, "comment is not closed (no -->)"))? + 3;
        } else if rest.starts_with(b"<![CDATA[") {
            match open.last_mut() {
                None => return Err(at(lt, "CDATA outside the root element")),
                Some(parent) => {
                    parent.text_line.get_or_insert(lines.of(lt));
                }
            }
            pos = find(bytes, lt + 9, b"]]>").ok_or_else(|| at(lt, "CDATA section is not closed (no ]]>)"))? + 3;
        } else if rest.starts_with(b"<?") {
            pos = find(bytes, lt + 2, b"?>").ok_or_else(|| at(lt, "processing instruction is not closed (no ?>)"))? + 2;
        } else if rest.starts_with(b"<!") {
            if !open.is_empty() || root.is_some() {
                return Err(at(lt, "a <!…> declaration inside or after the root element"));
            }
            pos = declaration_end(bytes, lt + 2).ok_or_else(|| at(lt, "a <!…> declaration is not closed (no '>')"))?;
        } else if rest.starts_with(b"</") {
            let name_end = (lt + 2..bytes.len())
                .find(|&offset| is_delimiter(bytes[offset]))
                .unwrap_or(bytes.len());
            let name = &text[lt + 2..name_end];
            let gt = skip_whitespace(bytes, name_end);
            if bytes.get(gt) != Some(&b'>') {
                return Err(at(lt, &format!("the end tag </{name} is not closed by '>'")));
            }
            let Some(mut element) = open.pop() else {
                return Err(at(lt, &format!("end tag </{name}> without a start tag")));
            };
            if element.name != name {
                return Err(at(
                    lt,
                    &format!(
                        "end tag </{name}> does not close <{}> (opened at line {})",
                        element.name, element.line
                    ),
                ));
            }
            element.span.end = gt + 1;
            pos = gt + 1;
            attach(element, &mut open, &mut root);
        } else {
            if open.is_empty()
                && let Some(first) = &root
            {
                return Err(at(
                    lt,
                    &format!("a second root element after <{}> (line {})", first.name, first.line),
                ));
            }
            if open.len() >= MAX_DEPTH {
                return Err(at(lt, &format!("elements are nested more than {MAX_DEPTH} deep")));
            }
            let (element, closed, end) = start_tag(text, lt, lines.of(lt)).map_err(|message| at(lt, &message))?;
            pos = end;
            if closed {
                attach(element, &mut open, &mut root);
            } else {
                open.push(element);
            }
        }
    }
    if let Some(element) = open.last() {
        return Err(problem!("line {}: <{}> is never closed", element.line, element.name));
    }
    root.ok_or_else(|| Problem::new("no XML element in the file"))
}
