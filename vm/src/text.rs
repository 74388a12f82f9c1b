//! The text format of a [`Program`] and of one [`Op`], printer and parser in one place: a
//! disassembler ([`write_program`], behind `impl Display` for [`Program`] and [`Op`]) and a
//! parser back ([`parse_program`], `Program::from_str`).
//!
//! Printing and parsing do not verify: every program, valid or not, prints and parses back to
//! itself (constants bit for bit), and printing a parsed text gives the canonical form.
//!
//! ```text
//! .poxel 1                        ; header: format version (optional when parsing)
//! .regs 14                        ; register count; all float ...
//! .mask r12 r13                   ; ... except these (at most 16 per line)
//! .field P vec3 r0 read           ; name type first-register [read] [write]
//! .field "my field" float r3 write  ; names that are not plain words are quoted
//! .const r4 0.5                   ; f32 as Rust's `{:?}` prints it (-0.0, inf, NaN, 1e-45)
//! .const r5 0x7fc00001            ; a NaN other than the canonical one, as its bits
//! .texture t0 "tex/wood \"2\".png" ; slots in order; \" \\ \n \r \t \u{..} escapes
//! .prologue                       ; the prologue's ops follow (only if it has any) ...
//!    0: mul.1 r7, r4, r4          ;   [index:] op, indices from 0
//! .code                           ; ... and the code's (per packet)
//!    0: add.3 r8, r0, r7.x        ; code: [index:] op as `Op`'s Display writes it
//!    1: lt r12, r0, r4
//! ```
//!
//! Ops before any `.prologue` line belong to the code; `.prologue` and `.code` switch the
//! section the following ops go to (each section's indices count from 0).
//!
//! Comments run from `;` to the end of the line. A component-wise op whose shape has broadcast
//! bits for float sources it does not have (only invalid programs do) prints its raw shape byte
//! as `.sHH` in hex instead of `.N`, e.g. `add.s81 r1, r2, r3`.

use crate::op::{Kind, Op};
use crate::program::{FieldSlot, FieldType, ParamSlot, Program, RegType};
use crate::Reg;
use std::fmt::{self, Write as _};
use std::str::FromStr;
use thiserror::Error;

/// The format version written in the header.
pub const VERSION: u32 = 1;
/// The largest `.regs` count the parser accepts (it allocates one entry per register).
pub const MAX_PARSED_REGISTERS: usize = 1 << 24;
/// How many registers one `.mask` line lists.
const MASKS_PER_LINE: usize = 16;

/// A syntax error in program text.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("line {line}: {message}")]
pub struct TextError {
    /// The line, counting from 1.
    pub line: usize,
    /// What was expected and what was found.
    pub message: String,
}

impl fmt::Display for Program {
    /// The text form (see the [module documentation](self)); `Program::from_str` parses it back.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_program(self, f)
    }
}

impl fmt::Display for Op {
    /// The text form: `mnemonic[.n] operand, operand, …` (see the module documentation).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_op(self, ShapeForm::Count, f)
    }
}

/// Writes `program` in the text format.
pub fn write_program(program: &Program, f: &mut fmt::Formatter<'_>) -> fmt::Result {
    writeln!(f, ".poxel {VERSION}")?;
    writeln!(f, ".regs {}", program.regs.len())?;
    let masks: Vec<usize> = (0..program.regs.len())
        .filter(|&r| program.regs[r] == RegType::Mask)
        .collect();
    for line in masks.chunks(MASKS_PER_LINE) {
        f.write_str(".mask")?;
        for r in line {
            write!(f, " r{r}")?;
        }
        f.write_char('\n')?;
    }
    for field in &program.fields {
        f.write_str(".field ")?;
        write_name(&field.name, f)?;
        write!(f, " {} r{}", field.ty.name(), field.reg.0)?;
        if field.read {
            f.write_str(" read")?;
        }
        if field.written {
            f.write_str(" write")?;
        }
        f.write_char('\n')?;
    }
    for &(reg, value) in &program.consts {
        write!(f, ".const r{} ", reg.0)?;
        write_f32(value, f)?;
        f.write_char('\n')?;
    }
    for param in &program.params {
        f.write_str(".param ")?;
        write_name(&param.name, f)?;
        write!(f, " {} r{}", param.ty.name(), param.reg.0)?;
        for &x in &param.value {
            f.write_char(' ')?;
            write_f32(x, f)?;
        }
        f.write_char('\n')?;
    }
    for (slot, path) in program.textures.iter().enumerate() {
        write!(f, ".texture t{slot} ")?;
        write_quoted(path, f)?;
        f.write_char('\n')?;
    }
    if !program.prologue.is_empty() {
        f.write_str(".prologue\n")?;
        write_ops(&program.prologue, f)?;
        f.write_str(".code\n")?;
    }
    write_ops(&program.code, f)
}

/// Writes `code` one op a line, each after its index.
fn write_ops(code: &[Op], f: &mut fmt::Formatter<'_>) -> fmt::Result {
    for (i, op) in code.iter().enumerate() {
        write!(f, "{i:4}: ")?;
        write_op(op, ShapeForm::Exact, f)?;
        f.write_char('\n')?;
    }
    Ok(())
}

/// How an op's shape is written after its mnemonic.
#[derive(Copy, Clone, PartialEq, Eq)]
enum ShapeForm {
    /// `.N`, the component count (broadcast bits show as `.x` on the sources).
    Count,
    /// `.N`, or `.sHH`, the raw shape byte, when it has broadcast bits for float sources the
    /// op does not have (only invalid programs do); so every program prints back to itself.
    Exact,
}

/// Writes one op: `mnemonic[.n] operand, operand, …`.
fn write_op(op: &Op, form: ShapeForm, f: &mut fmt::Formatter<'_>) -> fmt::Result {
    let operands = op.operands();
    let shape = op.shape();
    f.write_str(op.mnemonic())?;
    if operands.iter().any(|o| o.kind == Kind::Shape) {
        let float_sources = operands.iter().filter(|o| o.kind == Kind::FS).count();
        let stray = (float_sources..5).any(|i| shape.broadcast(i));
        if stray && form == ShapeForm::Exact {
            write!(f, ".s{:02x}", shape.0)?;
        } else {
            write!(f, ".{}", shape.n())?;
        }
    }
    let mut first = true;
    let mut fs = 0;
    for o in &operands {
        if o.kind == Kind::Shape {
            continue;
        }
        f.write_str(if first { " " } else { ", " })?;
        first = false;
        match o.kind {
            Kind::PC => write!(f, "@{}", o.value)?,
            Kind::IMM => write!(f, "{}", o.value)?,
            Kind::TEX => write!(f, "t{}", o.value)?,
            Kind::FS => {
                write!(f, "r{}", o.value)?;
                if shape.broadcast(fs) {
                    f.write_str(".x")?;
                }
                fs += 1;
            }
            _ => write!(f, "r{}", o.value)?,
        }
    }
    Ok(())
}

/// Writes `v` so that parsing gives back the same bits.
fn write_f32(v: f32, f: &mut fmt::Formatter<'_>) -> fmt::Result {
    if v.is_nan() && v.to_bits() != f32::NAN.to_bits() {
        write!(f, "0x{:08x}", v.to_bits())
    } else {
        write!(f, "{v:?}")
    }
}

/// True for names printed without quotes.
fn is_plain_word(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_alphanumeric() || c == '_')
}

fn write_name(s: &str, f: &mut fmt::Formatter<'_>) -> fmt::Result {
    if is_plain_word(s) {
        f.write_str(s)
    } else {
        write_quoted(s, f)
    }
}

fn write_quoted(s: &str, f: &mut fmt::Formatter<'_>) -> fmt::Result {
    f.write_char('"')?;
    for c in s.chars() {
        match c {
            '"' => f.write_str("\\\"")?,
            '\\' => f.write_str("\\\\")?,
            c => write_escaped_control(c, f)?,
        }
    }
    f.write_char('"')
}

/// Writes `c`, or for a control character its escape in a quoted string (`\n`, `\r`, `\t`,
/// `\u{1b}`).
fn write_escaped_control<W: fmt::Write + ?Sized>(c: char, f: &mut W) -> fmt::Result {
    match c {
        '\n' => f.write_str("\\n"),
        '\r' => f.write_str("\\r"),
        '\t' => f.write_str("\\t"),
        c if c.is_control() => write!(f, "\\u{{{:x}}}", c as u32),
        c => f.write_char(c),
    }
}

/// `text` with every control character written as a quoted string of the text format
/// writes it (`\n`, `\r`, `\t`, `\u{1b}`), every other character as it is: safe to show on
/// a terminal, which would act on an escape sequence echoed from an untrusted file (in a
/// message quoting its text or naming it).
///
/// ```
/// use poxel_vm::text::escape_controls;
/// assert_eq!(escape_controls("op `\u{1b}[31mx`"), "op `\\u{1b}[31mx`");
/// assert_eq!(escape_controls("plain \"text\""), "plain \"text\"");
/// ```
pub fn escape_controls(text: &str) -> std::borrow::Cow<'_, str> {
    if !text.chars().any(char::is_control) {
        return std::borrow::Cow::Borrowed(text);
    }
    let mut escaped = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        // Writing to a String cannot fail.
        let _ = write_escaped_control(c, &mut escaped);
    }
    std::borrow::Cow::Owned(escaped)
}

impl FromStr for Program {
    type Err = TextError;
    /// Parses the text format (see [`crate::text`]).
    fn from_str(text: &str) -> Result<Program, TextError> {
        parse_program(text)
    }
}

/// Parses a program from the text format.
///
/// ```
/// use poxel_vm::Program;
///
/// let p: Program = ".regs 2\n.const r0 0.5\nadd.1 r1, r0, r0.x".parse().unwrap();
/// assert_eq!(p.to_string(), ".poxel 1\n.regs 2\n.const r0 0.5\n   0: add.1 r1, r0, r0.x\n");
///
/// let e = ".regs 2\nadd.1 r1".parse::<Program>().unwrap_err();
/// assert_eq!(e.to_string(), "line 2: `add` takes 3 operands (FD, FS, FS), found 1");
/// ```
pub fn parse_program(text: &str) -> Result<Program, TextError> {
    parse_program_with_lines(text).map(|parsed| parsed.program)
}

/// A parsed program with the text line of each op, so a verifier error about op `i` can name
/// the line it was written on (`poxel verify`).
#[derive(Clone, Debug, PartialEq)]
pub struct ParsedProgram {
    /// The program.
    pub program: Program,
    /// The 1-based line of each op of `program.code`.
    pub op_lines: Vec<usize>,
    /// The 1-based line of each op of `program.prologue`.
    pub prologue_lines: Vec<usize>,
}

impl ParsedProgram {
    /// The line op `op` of the code was written on (`None` for an index past the code).
    pub fn line_of(&self, op: usize) -> Option<usize> {
        self.op_lines.get(op).copied()
    }

    /// The line of the op a verifier error names, in its section (`None` for a
    /// program-level error).
    pub fn line_of_error(&self, error: &crate::VerifyError) -> Option<usize> {
        let lines = if error.prologue {
            &self.prologue_lines
        } else {
            &self.op_lines
        };
        error.op.and_then(|op| lines.get(op).copied())
    }
}

/// [`parse_program`], also recording the line of each op.
pub fn parse_program_with_lines(text: &str) -> Result<ParsedProgram, TextError> {
    let mut parser = Parser::default();
    let mut op_lines = Vec::new();
    let mut prologue_lines = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let line = n + 1;
        let fail = |message: String| TextError { line, message };
        let content = strip_comment(raw).map_err(fail)?.trim();
        if content.is_empty() {
            continue;
        }
        let result = if content.starts_with('.') {
            parser.directive(content)
        } else {
            if parser.in_prologue {
                prologue_lines.push(line);
            } else {
                op_lines.push(line);
            }
            parser.code_line(content)
        };
        result.map_err(fail)?;
        parser.seen_line = true;
    }
    Ok(ParsedProgram {
        program: parser.program,
        op_lines,
        prologue_lines,
    })
}

#[derive(Default)]
struct Parser {
    program: Program,
    seen_regs: bool,
    seen_line: bool,
    /// Ops go to the prologue (after `.prologue`, until `.code`).
    in_prologue: bool,
    /// A `.prologue` line was seen.
    seen_prologue: bool,
}

/// A token of a directive line.
enum Token<'a> {
    Word(&'a str),
    Quoted(String),
}

impl Token<'_> {
    fn describe(&self) -> String {
        match self {
            Token::Word(w) => format!("`{w}`"),
            Token::Quoted(s) => format!("the string {s:?}"),
        }
    }
}

impl Parser {
    fn directive(&mut self, content: &str) -> Result<(), String> {
        let tokens = tokenize(content)?;
        let Some(Token::Word(name)) = tokens.first() else {
            unreachable!("a directive line starts with its name");
        };
        let args = &tokens[1..];
        match *name {
            ".poxel" => {
                if self.seen_line {
                    return Err("the `.poxel` header must be the first line".into());
                }
                let [version] = args else {
                    return Err("expected `.poxel VERSION`".into());
                };
                let v = word(version, "a version number")?;
                if v != VERSION.to_string() {
                    return Err(format!(
                        "format version {v} is not supported (this parser reads {VERSION})"
                    ));
                }
            }
            ".regs" => {
                if self.seen_regs {
                    return Err("`.regs` given twice".into());
                }
                let [count] = args else {
                    return Err("expected `.regs COUNT`".into());
                };
                let count: usize = number(word(count, "a register count")?, "a register count")?;
                if count > MAX_PARSED_REGISTERS {
                    return Err(format!(
                        "{count} registers (the parser takes at most {MAX_PARSED_REGISTERS})"
                    ));
                }
                self.program.regs = vec![RegType::Float; count];
                self.seen_regs = true;
            }
            ".mask" => {
                if !self.seen_regs {
                    return Err("`.mask` before `.regs`".into());
                }
                if args.is_empty() {
                    return Err("expected mask registers after `.mask`".into());
                }
                for t in args {
                    let w = word(t, "a register like `r5`")?;
                    let r: usize = prefixed(w, 'r', "a register like `r5`")?;
                    match self.program.regs.get_mut(r) {
                        None => {
                            return Err(format!(
                                "mask register r{r} is outside the {} registers of `.regs`",
                                self.program.regs.len()
                            ))
                        }
                        Some(RegType::Mask) => return Err(format!("r{r} is listed twice")),
                        Some(class) => *class = RegType::Mask,
                    }
                }
            }
            ".prologue" => {
                if !args.is_empty() {
                    return Err("`.prologue` takes no arguments".into());
                }
                if self.seen_prologue {
                    return Err("`.prologue` given twice".into());
                }
                if !self.program.code.is_empty() {
                    return Err(
                        "`.prologue` after ops of the code (the prologue comes first)".into(),
                    );
                }
                self.seen_prologue = true;
                self.in_prologue = true;
            }
            ".code" => {
                if !args.is_empty() {
                    return Err("`.code` takes no arguments".into());
                }
                if !self.in_prologue {
                    return Err("`.code` without a `.prologue` before it".into());
                }
                self.in_prologue = false;
            }
            ".field" => self.field(args)?,
            ".param" => self.param(args)?,
            ".const" => {
                let [reg, value] = args else {
                    return Err("expected `.const rN VALUE`".into());
                };
                let reg = register(word(reg, "a register like `r5`")?)?;
                let value = parse_f32(word(value, "a number")?)?;
                self.program.consts.push((reg, value));
            }
            ".texture" => {
                let [slot, path] = args else {
                    return Err("expected `.texture tN \"path\"`".into());
                };
                let slot: usize =
                    prefixed(word(slot, "a slot like `t0`")?, 't', "a slot like `t0`")?;
                let expected = self.program.textures.len();
                if slot != expected {
                    return Err(format!(
                        "texture slot t{slot} out of order: expected t{expected}"
                    ));
                }
                let Token::Quoted(path) = path else {
                    return Err(format!("expected a quoted path, found {}", path.describe()));
                };
                self.program.textures.push(path.clone());
            }
            other => {
                return Err(format!(
                    "unknown directive `{other}` (expected .poxel, .regs, .mask, .field, \
                     .param, .const, .texture, .prologue or .code)"
                ))
            }
        }
        Ok(())
    }

    fn field(&mut self, args: &[Token]) -> Result<(), String> {
        let [name, ty, reg, flags @ ..] = args else {
            return Err("expected `.field NAME TYPE rN [read] [write]`".into());
        };
        let name = match name {
            Token::Word(w) => w.to_string(),
            Token::Quoted(s) => s.clone(),
        };
        let ty_name = word(ty, "a field type")?;
        let ty = FieldType::from_name(ty_name).ok_or_else(|| {
            format!(
                "unknown field type `{ty_name}` (expected float, int, bool, vec2, vec3 or color)"
            )
        })?;
        let reg = register(word(reg, "a register like `r5`")?)?;
        let (mut read, mut written) = (false, false);
        for flag in flags {
            let seen = match word(flag, "`read` or `write`")? {
                "read" => &mut read,
                "write" => &mut written,
                other => return Err(format!("expected `read` or `write`, found `{other}`")),
            };
            if *seen {
                return Err("a field flag is given twice".into());
            }
            *seen = true;
        }
        self.program.fields.push(FieldSlot {
            name,
            ty,
            reg,
            read,
            written,
        });
        Ok(())
    }

    fn param(&mut self, args: &[Token]) -> Result<(), String> {
        let [name, ty, reg, values @ ..] = args else {
            return Err("expected `.param NAME TYPE rN VALUE…`".into());
        };
        let name = match name {
            Token::Word(w) => w.to_string(),
            Token::Quoted(s) => s.clone(),
        };
        let ty_name = word(ty, "a parameter type")?;
        let ty = FieldType::from_name(ty_name).ok_or_else(|| {
            format!(
                "unknown parameter type `{ty_name}` (expected float, int, bool, vec2, vec3 or color)"
            )
        })?;
        let reg = register(word(reg, "a register like `r5`")?)?;
        if values.len() != ty.components() {
            return Err(format!(
                "a {} parameter takes {} values, found {}",
                ty.name(),
                ty.components(),
                values.len()
            ));
        }
        let value = values
            .iter()
            .map(|v| parse_f32(word(v, "a number")?))
            .collect::<Result<Vec<f32>, String>>()?;
        self.program.params.push(ParamSlot {
            name,
            ty,
            reg,
            value,
        });
        Ok(())
    }

    fn code_line(&mut self, content: &str) -> Result<(), String> {
        let section = if self.in_prologue {
            &mut self.program.prologue
        } else {
            &mut self.program.code
        };
        let expected = section.len();
        let body = match content.split_once(':') {
            Some((index, body)) => {
                let index = index.trim();
                let i: usize = index
                    .parse()
                    .map_err(|_| format!("expected an op index before `:`, found `{index}`"))?;
                if i != expected {
                    return Err(format!("op index {i} out of sequence: expected {expected}"));
                }
                body.trim()
            }
            None => content,
        };
        section.push(parse_op(body)?);
        Ok(())
    }
}

/// Parses `mnemonic[.suffix] operand, operand, …`.
fn parse_op(body: &str) -> Result<Op, String> {
    let (head, rest) = match body.find(char::is_whitespace) {
        Some(i) => (&body[..i], body[i..].trim()),
        None => (body, ""),
    };
    let (mnemonic, suffix) = match head.split_once('.') {
        Some((m, s)) => (m, Some(s)),
        None => (head, None),
    };
    let Some(kinds) = Op::signature(mnemonic) else {
        return Err(format!("unknown op `{mnemonic}`"));
    };
    let has_shape = kinds.contains(&Kind::Shape);
    let mut shape: u8 = match (has_shape, suffix) {
        (true, None) => {
            return Err(format!(
                "`{mnemonic}` needs a component count, e.g. `{mnemonic}.3`"
            ))
        }
        (false, Some(s)) => {
            return Err(format!(
                "`{mnemonic}` takes no component count, found `.{s}`"
            ))
        }
        (false, None) => 0,
        (true, Some(s)) => {
            if let Some(hex) = s.strip_prefix('s') {
                u8::from_str_radix(hex, 16)
                    .map_err(|_| format!("expected a raw shape byte like `.s83`, found `.{s}`"))?
            } else {
                match s.parse::<u8>() {
                    Ok(n) if n <= 7 => n,
                    _ => {
                        return Err(format!(
                            "expected a component count 0 to 7 after `{mnemonic}.`, found `{s}`"
                        ))
                    }
                }
            }
        }
    };
    let operand_kinds: Vec<Kind> = kinds
        .iter()
        .copied()
        .filter(|&k| k != Kind::Shape)
        .collect();
    let texts: Vec<&str> = if rest.is_empty() {
        Vec::new()
    } else {
        rest.split(',').map(str::trim).collect()
    };
    if texts.len() != operand_kinds.len() {
        let names: Vec<String> = operand_kinds.iter().map(|k| format!("{k:?}")).collect();
        return Err(format!(
            "`{mnemonic}` takes {} operand{} ({}), found {}",
            operand_kinds.len(),
            if operand_kinds.len() == 1 { "" } else { "s" },
            names.join(", "),
            texts.len()
        ));
    }
    let mut values = Vec::with_capacity(kinds.len());
    let mut operand = 0;
    let mut float_source = 0;
    for &kind in kinds {
        if kind == Kind::Shape {
            values.push(0); // filled in below, once the broadcast markers are known
            continue;
        }
        let text = texts[operand];
        let context = |what: &str| {
            format!(
                "operand {} of `{mnemonic}`: expected {what}, found `{text}`",
                operand + 1
            )
        };
        let value = match kind {
            Kind::PC => prefixed::<u32>(text, '@', "a jump target like `@12`")
                .map_err(|_| context("a jump target like `@12`"))?,
            Kind::IMM => text
                .parse::<u32>()
                .map_err(|_| context("an unsigned number"))?,
            Kind::TEX => prefixed::<u16>(text, 't', "a texture slot like `t0`")
                .map_err(|_| context("a texture slot like `t0`"))? as u32,
            Kind::FS => {
                let (reg, broadcast) = match text.strip_suffix(".x") {
                    Some(r) => (r, true),
                    None => (text, false),
                };
                if broadcast {
                    shape |= 8 << float_source;
                }
                float_source += 1;
                register(reg)
                    .map_err(|_| context("a register like `r4` or `r4.x`"))?
                    .0 as u32
            }
            _ => {
                register(text)
                    .map_err(|_| context("a register like `r4`"))?
                    .0 as u32
            }
        };
        values.push(value);
        operand += 1;
    }
    if let Some(i) = kinds.iter().position(|&k| k == Kind::Shape) {
        values[i] = shape as u32;
    }
    Op::from_operands(mnemonic, &values)
        .ok_or_else(|| format!("operands of `{mnemonic}` do not fit their fields"))
}

/// Removes a `;` comment (outside quotes) from a line.
fn strip_comment(line: &str) -> Result<&str, String> {
    let mut quoted = false;
    let mut escaped = false;
    for (i, c) in line.char_indices() {
        if quoted {
            match (escaped, c) {
                (true, _) => escaped = false,
                (false, '\\') => escaped = true,
                (false, '"') => quoted = false,
                _ => {}
            }
        } else if c == '"' {
            quoted = true;
        } else if c == ';' {
            return Ok(&line[..i]);
        }
    }
    if quoted {
        return Err("unterminated string".into());
    }
    Ok(line)
}

/// Splits a directive line into words and quoted strings.
fn tokenize(content: &str) -> Result<Vec<Token<'_>>, String> {
    let mut tokens = Vec::new();
    let mut rest = content.trim_start();
    while !rest.is_empty() {
        if let Some(after) = rest.strip_prefix('"') {
            let (s, len) = unquote(after)?;
            tokens.push(Token::Quoted(s));
            rest = &after[len..];
            if rest.starts_with(|c: char| !c.is_whitespace()) {
                return Err("expected a space after a closing quote".into());
            }
        } else {
            let end = rest.find(char::is_whitespace).unwrap_or(rest.len());
            tokens.push(Token::Word(&rest[..end]));
            rest = &rest[end..];
        }
        rest = rest.trim_start();
    }
    Ok(tokens)
}

/// Decodes a string body after its opening quote; returns it and the bytes consumed
/// (including the closing quote).
fn unquote(s: &str) -> Result<(String, usize), String> {
    let mut out = String::new();
    let mut chars = s.char_indices();
    while let Some((i, c)) = chars.next() {
        match c {
            '"' => return Ok((out, i + 1)),
            '\\' => {
                let Some((_, e)) = chars.next() else { break };
                match e {
                    '"' => out.push('"'),
                    '\\' => out.push('\\'),
                    'n' => out.push('\n'),
                    'r' => out.push('\r'),
                    't' => out.push('\t'),
                    'u' => {
                        let rest = &s[i + 2..];
                        let close = rest
                            .strip_prefix('{')
                            .and_then(|r| r.find('}'))
                            .ok_or("expected `\\u{HEX}`")?;
                        let hex = &rest[1..close + 1];
                        let ch = u32::from_str_radix(hex, 16)
                            .ok()
                            .and_then(char::from_u32)
                            .ok_or_else(|| format!("`\\u{{{hex}}}` is not a character"))?;
                        out.push(ch);
                        // Skip `{HEX}`.
                        for _ in 0..close + 2 {
                            chars.next();
                        }
                    }
                    other => return Err(format!("unknown escape `\\{other}` in a string")),
                }
            }
            c => out.push(c),
        }
    }
    Err("unterminated string".into())
}

fn word<'a>(t: &'a Token, what: &str) -> Result<&'a str, String> {
    match t {
        Token::Word(w) => Ok(w),
        Token::Quoted(_) => Err(format!("expected {what}, found {}", t.describe())),
    }
}

fn number<T: FromStr>(s: &str, what: &str) -> Result<T, String> {
    s.parse()
        .map_err(|_| format!("expected {what}, found `{s}`"))
}

/// Parses `<prefix><number>`, e.g. `r12`, `t0`, `@7`.
fn prefixed<T: FromStr>(s: &str, prefix: char, what: &str) -> Result<T, String> {
    match s.strip_prefix(prefix) {
        Some(n) if n.bytes().all(|b| b.is_ascii_digit()) => number(n, what),
        _ => Err(format!("expected {what}, found `{s}`")),
    }
}

fn register(s: &str) -> Result<Reg, String> {
    prefixed::<u16>(s, 'r', "a register like `r5` (at most r65535)").map(Reg)
}

fn parse_f32(s: &str) -> Result<f32, String> {
    if let Some(hex) = s.strip_prefix("0x") {
        return u32::from_str_radix(hex, 16)
            .map(f32::from_bits)
            .map_err(|_| format!("expected 8 hex digits of f32 bits after `0x`, found `{s}`"));
    }
    s.parse::<f32>().map_err(|_| {
        format!("expected a number (like 0.5, -0.0, inf, NaN or 0x7fc00001), found `{s}`")
    })
}
