//! The lexer: source text to tokens with byte spans. Comments are `// …` and `/* … */`.

use crate::diag::{Diagnostic, Span};

/// A token kind.
#[derive(Clone, Debug, PartialEq)]
pub enum Tok {
    /// An identifier or keyword.
    Ident(String),
    /// An integer literal (no `.` or exponent).
    Int(i64),
    /// A float literal.
    Float(f64),
    /// A string literal (escapes resolved).
    Str(String),
    /// Punctuation or an operator, e.g. `>>`, `+=`, `(`.
    Punct(&'static str),
    /// End of input.
    Eof,
}

impl Tok {
    /// How the token is described in "expected … found …" messages.
    pub fn describe(&self) -> String {
        match self {
            Tok::Ident(s) => format!("`{s}`"),
            Tok::Int(n) => format!("number `{n}`"),
            Tok::Float(x) => format!("number `{x}`"),
            Tok::Str(_) => "a string".into(),
            Tok::Punct(p) => format!("`{p}`"),
            Tok::Eof => "end of file".into(),
        }
    }
}

/// A token and where it is.
#[derive(Clone, Debug, PartialEq)]
pub struct Token {
    /// What it is.
    pub tok: Tok,
    /// Where it is.
    pub span: Span,
}

const PUNCTS: &[&str] = &[
    ">>", "+=", "-=", "*=", "/=", "==", "!=", "<=", ">=", "&&", "||", "(", ")", "{", "}", ",", ";",
    ":", ".", "=", "+", "-", "*", "/", "<", ">", "!", "%",
];

/// Splits `text` (file `file`) into tokens, ending with [`Tok::Eof`]; bad characters and
/// unterminated strings or comments are reported and skipped.
pub fn lex(file: u32, text: &str, errors: &mut Vec<Diagnostic>) -> Vec<Token> {
    let bytes = text.as_bytes();
    let mut toks = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        let start = i;
        if c.is_ascii_whitespace() {
            i += 1;
            continue;
        }
        if c == b'/' && bytes.get(i + 1) == Some(&b'/') {
            while i < bytes.len() && bytes[i] != b'\n' {
                i += 1;
            }
            continue;
        }
        if c == b'/' && bytes.get(i + 1) == Some(&b'*') {
            i = block_comment(file, bytes, start, errors);
            continue;
        }
        let (tok, end) = if c.is_ascii_alphabetic() || c == b'_' {
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            (Tok::Ident(text[start..i].to_string()), i)
        } else if c.is_ascii_digit()
            || (c == b'.' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit))
        {
            number(file, text, start, errors)
        } else if c == b'"' {
            string(file, text, start, errors)
        } else if let Some(p) = PUNCTS.iter().find(|p| text[i..].starts_with(**p)) {
            (Tok::Punct(p), i + p.len())
        } else {
            let ch = text[i..].chars().next().unwrap_or('?');
            i += ch.len_utf8();
            errors.push(Diagnostic::error(
                Span::new(file, start, i),
                format!("unexpected character `{}`", ch.escape_debug()),
                "not part of the language",
            ));
            continue;
        };
        toks.push(Token {
            tok,
            span: Span::new(file, start, end),
        });
        i = end;
    }
    toks.push(Token {
        tok: Tok::Eof,
        span: Span::new(file, bytes.len(), bytes.len()),
    });
    toks
}

/// Skips the `/* … */` comment at `start`; returns the index after it (the end of the text,
/// reported, if it is never closed).
fn block_comment(file: u32, bytes: &[u8], start: usize, errors: &mut Vec<Diagnostic>) -> usize {
    let mut i = start + 2;
    loop {
        if i + 1 >= bytes.len() {
            errors.push(
                Diagnostic::error(
                    Span::new(file, start, start + 2),
                    "unterminated comment",
                    "this comment is never closed",
                )
                .with_help("close it with `*/`"),
            );
            return bytes.len();
        }
        if bytes[i] == b'*' && bytes[i + 1] == b'/' {
            return i + 2;
        }
        i += 1;
    }
}

/// The number literal at `start` (digits, an optional fraction and exponent) and the index
/// after it; one out of range is reported and reads as 0.
fn number(file: u32, text: &str, start: usize, errors: &mut Vec<Diagnostic>) -> (Tok, usize) {
    let bytes = text.as_bytes();
    let mut i = start;
    let mut float = false;
    while i < bytes.len() && bytes[i].is_ascii_digit() {
        i += 1;
    }
    if i < bytes.len()
        && bytes[i] == b'.'
        && !bytes
            .get(i + 1)
            .is_some_and(|b| b.is_ascii_alphabetic() || *b == b'_')
    {
        float = true;
        i += 1;
        while i < bytes.len() && bytes[i].is_ascii_digit() {
            i += 1;
        }
    }
    if i < bytes.len() && (bytes[i] == b'e' || bytes[i] == b'E') {
        let mut j = i + 1;
        if j < bytes.len() && (bytes[j] == b'+' || bytes[j] == b'-') {
            j += 1;
        }
        if j < bytes.len() && bytes[j].is_ascii_digit() {
            float = true;
            i = j;
            while i < bytes.len() && bytes[i].is_ascii_digit() {
                i += 1;
            }
        }
    }
    let s = &text[start..i];
    let span = Span::new(file, start, i);
    let tok = if float {
        match s.parse::<f64>() {
            Ok(x) if x.is_finite() && (x == 0.0 || x.abs() <= f32::MAX as f64) => Tok::Float(x),
            _ => {
                errors.push(number_too_large(span, s));
                Tok::Float(0.0)
            }
        }
    } else {
        match s.parse::<i64>() {
            Ok(n) if n <= 1 << 24 => Tok::Int(n),
            _ => {
                errors.push(number_too_large(span, s));
                Tok::Int(0)
            }
        }
    };
    (tok, i)
}

/// The string literal at `start` (escapes resolved) and the index after it; an unknown
/// escape or a missing closing quote on the line is reported.
fn string(file: u32, text: &str, start: usize, errors: &mut Vec<Diagnostic>) -> (Tok, usize) {
    let bytes = text.as_bytes();
    let mut i = start + 1;
    let mut s = String::new();
    let mut closed = false;
    while i < bytes.len() {
        match bytes[i] {
            b'"' => {
                i += 1;
                closed = true;
                break;
            }
            b'\n' => break,
            b'\\' if i + 1 < bytes.len() => {
                let e = bytes[i + 1];
                s.push(match e {
                    b'n' => '\n',
                    b't' => '\t',
                    b'\\' => '\\',
                    b'"' => '"',
                    _ => {
                        errors.push(Diagnostic::error(
                            Span::new(file, i, i + 2),
                            "unknown escape in string",
                            "not one of \\n \\t \\\\ \\\"",
                        ));
                        '?'
                    }
                });
                i += 2;
                if !e.is_ascii() {
                    // Skip the rest of a multi-byte character after the backslash.
                    while i < bytes.len() && !text.is_char_boundary(i) {
                        i += 1;
                    }
                }
            }
            _ => {
                let ch = text[i..].chars().next().unwrap_or('?');
                s.push(ch);
                i += ch.len_utf8();
            }
        }
    }
    if !closed {
        errors.push(
            Diagnostic::error(
                Span::new(file, start, i),
                "unterminated string",
                "this string has no closing quote",
            )
            .with_help("strings end with `\"` on the same line"),
        );
    }
    (Tok::Str(s), i)
}

/// [`lex`] for text that starts at byte `base` of file `file` (a shader expression inside a
/// scene file): every span, of the tokens and of the errors, is in the file's coordinates.
pub fn lex_at(file: u32, text: &str, base: usize, errors: &mut Vec<Diagnostic>) -> Vec<Token> {
    let first_error = errors.len();
    let mut toks = lex(file, text, errors);
    let shift = |span: &mut Span| {
        if span.file == file {
            span.start += base as u32;
            span.end += base as u32;
        }
    };
    for t in &mut toks {
        shift(&mut t.span);
    }
    for d in &mut errors[first_error..] {
        shift(&mut d.span);
        for (span, _) in &mut d.secondary {
            shift(span);
        }
    }
    toks
}

fn number_too_large(span: Span, s: &str) -> Diagnostic {
    let shown: String = s.chars().take(24).collect();
    Diagnostic::error(
        span,
        format!("number `{shown}` is out of range"),
        "too large",
    )
    .with_note("floats must fit an f32 (about 3.4e38); integers must be at most 2^24 = 16777216")
}
