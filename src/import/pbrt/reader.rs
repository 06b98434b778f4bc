//! pbrt-v3 files as tokens, and the typed parameter lists of directives.

use crate::core::error::{Error, Result};
use std::path::{Path, PathBuf};

/// One token and where it came from.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Tok {
    Str(String),
    Num(f64),
    Open,
    Close,
    Ident(String),
}

#[derive(Clone, Debug)]
pub(super) struct Token {
    pub(super) tok: Tok,
    pub(super) file: usize,
    pub(super) line: u32,
}

/// A parameter's values.
#[derive(Clone, Debug)]
pub(super) enum Values {
    Nums(Vec<f64>),
    Strs(Vec<String>),
    Bools(Vec<bool>),
}

#[derive(Clone, Debug)]
pub(super) struct Param {
    pub(super) ty: String,
    pub(super) name: String,
    pub(super) values: Values,
    pub(super) used: std::cell::Cell<bool>,
}

impl Param {
    /// Whether pbrt-v3 would find it as a spectrum ([`Params::spectrum`]).
    pub(super) fn is_spectrum(&self) -> bool {
        matches!(self.ty.as_str(), "rgb" | "color")
            && matches!(&self.values, Values::Nums(v) if v.len() == 3)
    }
}

/// The parameter list of one directive.
pub(super) struct Params {
    pub(super) what: String,
    pub(super) at: String,
    pub(super) items: Vec<Param>,
}

pub(super) struct Reader {
    pub(super) files: Vec<PathBuf>,
    pub(super) tokens: Vec<Token>,
    pub(super) pos: usize,
    pub(super) warnings: Vec<String>,
}

/// Converts a pbrt-v3 file to a JSON scene; warnings name file, line and item.
impl Reader {
    pub(super) fn loc(&self, t: &Token) -> String {
        format!("{}:{}", self.files[t.file].display(), t.line)
    }

    pub(super) fn tokenize_file(
        &mut self,
        path: &Path,
        from: Option<&Token>,
    ) -> Result<Vec<Token>> {
        let text = std::fs::read_to_string(path).map_err(|e| match from {
            Some(t) => Error::msg(format!(
                "{}: Include \"{}\": {e}",
                self.loc(t),
                path.display()
            )),
            None => Error::io(path, e),
        })?;
        self.files.push(path.to_path_buf());
        let file = self.files.len() - 1;
        let mut out = Vec::new();
        let mut chars = text.char_indices().peekable();
        let mut line = 1u32;
        while let Some((i, c)) = chars.next() {
            let tok = match c {
                '\n' => {
                    line += 1;
                    continue;
                }
                c if c.is_whitespace() => continue,
                '#' => {
                    while chars.peek().is_some_and(|(_, c)| *c != '\n') {
                        chars.next();
                    }
                    continue;
                }
                '[' => Tok::Open,
                ']' => Tok::Close,
                '"' => {
                    let start = line;
                    let mut s = String::new();
                    loop {
                        match chars.next() {
                            Some((_, '"')) => break,
                            Some((_, '\n')) | None => {
                                return Err(self.err(file, start, "unterminated string"));
                            }
                            Some((_, ch)) => s.push(ch),
                        }
                    }
                    Tok::Str(s)
                }
                _ => {
                    let mut end = i + c.len_utf8();
                    while let Some(&(j, ch)) = chars.peek() {
                        if ch.is_whitespace() || ch == '[' || ch == ']' || ch == '"' || ch == '#' {
                            break;
                        }
                        end = j + ch.len_utf8();
                        chars.next();
                    }
                    let word = &text[i..end];
                    match word.parse::<f64>() {
                        Ok(x) if x.is_finite() => Tok::Num(x),
                        Ok(_) => {
                            return Err(self.err(
                                file,
                                line,
                                &format!("\"{word}\" is not a finite number"),
                            ))
                        }
                        Err(_) if word.chars().next().is_some_and(|c| c.is_ascii_alphabetic()) => {
                            Tok::Ident(word.to_string())
                        }
                        Err(_) => {
                            return Err(self.err(file, line, &format!("unexpected \"{word}\"")))
                        }
                    }
                }
            };
            out.push(Token { tok, file, line });
        }
        Ok(out)
    }

    /// The folder of the file `t` came from: relative paths in it resolve there.
    pub(super) fn dir_of(&self, t: &Token) -> PathBuf {
        self.files[t.file]
            .parent()
            .unwrap_or(Path::new("."))
            .to_path_buf()
    }

    pub(super) fn err(&self, file: usize, line: u32, msg: &str) -> Error {
        Error::msg(format!("{}:{line}: {msg}", self.files[file].display()))
    }

    pub(super) fn err_at(&self, t: &Token, msg: &str) -> Error {
        self.err(t.file, t.line, msg)
    }

    pub(super) fn last(&self) -> Token {
        self.tokens
            .get(self.pos.saturating_sub(1))
            .cloned()
            .unwrap_or(Token {
                tok: Tok::Close,
                file: 0,
                line: 1,
            })
    }

    pub(super) fn next(&mut self) -> Option<Token> {
        let t = self.tokens.get(self.pos).cloned();
        self.pos += t.is_some() as usize;
        t
    }

    pub(super) fn peek(&self) -> Option<&Tok> {
        self.tokens.get(self.pos).map(|t| &t.tok)
    }

    pub(super) fn num(&mut self) -> Result<f64> {
        match self.next() {
            Some(Token {
                tok: Tok::Num(x), ..
            }) => Ok(x),
            Some(t) => Err(self.err_at(&t, "expected a number")),
            None => Err(self.err_at(&self.last(), "file ends where a number was expected")),
        }
    }

    pub(super) fn nums(&mut self, n: usize) -> Result<Vec<f64>> {
        (0..n).map(|_| self.num()).collect()
    }

    /// A bracketed list of numbers, or `n` bare numbers.
    pub(super) fn num_list(&mut self, n: usize) -> Result<Vec<f64>> {
        if self.peek() == Some(&Tok::Open) {
            self.next();
            let v = self.nums(n)?;
            match self.next() {
                Some(Token {
                    tok: Tok::Close, ..
                }) => Ok(v),
                Some(t) => Err(self.err_at(&t, &format!("expected ] after {n} numbers"))),
                None => Err(self.err_at(&self.last(), "file ends inside [ ]")),
            }
        } else {
            self.nums(n)
        }
    }

    pub(super) fn string(&mut self) -> Result<String> {
        match self.next() {
            Some(Token {
                tok: Tok::Str(s), ..
            }) => Ok(s),
            Some(t) => Err(self.err_at(&t, "expected a quoted string")),
            None => Err(self.err_at(&self.last(), "file ends where a string was expected")),
        }
    }

    /// The parameter list following a directive's type string.
    pub(super) fn params(&mut self, what: &str, at: &Token) -> Result<Params> {
        let mut items = Vec::new();
        while let Some(Tok::Str(_)) = self.peek() {
            let decl_tok = self.next().expect("peeked");
            let Tok::Str(decl) = &decl_tok.tok else {
                unreachable!()
            };
            let mut parts = decl.split_whitespace();
            let (Some(ty), Some(name), None) = (parts.next(), parts.next(), parts.next()) else {
                return Err(self.err_at(&decl_tok, &format!("\"{decl}\": expected \"type name\"")));
            };
            let mut raw = Vec::new();
            if self.peek() == Some(&Tok::Open) {
                self.next();
                loop {
                    match self.next() {
                        Some(Token {
                            tok: Tok::Close, ..
                        }) => break,
                        Some(Token {
                            tok: t @ (Tok::Num(_) | Tok::Str(_)),
                            ..
                        }) => raw.push(t),
                        Some(t) => return Err(self.err_at(&t, "expected a value or ]")),
                        None => {
                            return Err(self.err_at(&decl_tok, "file ends inside a parameter's [ ]"))
                        }
                    }
                }
            } else {
                match self.next() {
                    Some(Token {
                        tok: t @ (Tok::Num(_) | Tok::Str(_)),
                        ..
                    }) => raw.push(t),
                    _ => return Err(self.err_at(&decl_tok, &format!("\"{decl}\": missing value"))),
                }
            }
            let values =
                match ty {
                    "float" | "integer" | "rgb" | "color" | "point" | "point2" | "point3"
                    | "normal" | "normal3" | "vector" | "vector2" | "vector3" => Values::Nums(
                        raw.iter()
                            .map(|t| match t {
                                Tok::Num(x) => Ok(*x),
                                _ => Err(self
                                    .err_at(&decl_tok, &format!("\"{decl}\": expected numbers"))),
                            })
                            .collect::<Result<_>>()?,
                    ),
                    "string" | "texture" => Values::Strs(
                        raw.iter()
                            .map(|t| match t {
                                Tok::Str(s) => Ok(s.clone()),
                                _ => Err(self
                                    .err_at(&decl_tok, &format!("\"{decl}\": expected strings"))),
                            })
                            .collect::<Result<_>>()?,
                    ),
                    "bool" => Values::Bools(
                        raw.iter()
                            .map(|t| match t {
                                Tok::Str(s) if s == "true" => Ok(true),
                                Tok::Str(s) if s == "false" => Ok(false),
                                _ => Err(self.err_at(
                                    &decl_tok,
                                    &format!("\"{decl}\": expected \"true\" or \"false\""),
                                )),
                            })
                            .collect::<Result<_>>()?,
                    ),
                    "blackbody" | "spectrum" => {
                        Values::Nums(self.spectrum_rgb(ty, &raw, &decl_tok, decl)?)
                    }
                    other => {
                        return Err(self.err_at(
                            &decl_tok,
                            &format!("\"{decl}\": unsupported parameter type \"{other}\""),
                        ))
                    }
                };
            // Spectra are read as the RGB pbrt-v3 converts them to.
            let ty = if matches!(ty, "blackbody" | "spectrum") {
                "rgb"
            } else {
                ty
            };
            items.push(Param {
                ty: ty.to_string(),
                name: name.to_string(),
                values,
                used: Default::default(),
            });
        }
        Ok(Params {
            what: what.to_string(),
            at: self.loc(at),
            items,
        })
    }
}

impl Reader {
    /// The RGB values of a `blackbody` ([T scale] pairs) or `spectrum` (λ/value pairs, or
    /// .spd file names relative to the main scene file, as pbrt-v3 resolves them) parameter.
    fn spectrum_rgb(&self, ty: &str, raw: &[Tok], at: &Token, decl: &str) -> Result<Vec<f64>> {
        let err = |m: String| self.err_at(at, &format!("\"{decl}\": {m}"));
        let nums: Option<Vec<f64>> = raw
            .iter()
            .map(|t| match t {
                Tok::Num(x) => Some(*x),
                _ => None,
            })
            .collect();
        let rgb: Vec<[f64; 3]> = match (ty, nums) {
            ("blackbody", Some(v)) if !v.is_empty() && v.len() % 2 == 0 => v
                .chunks_exact(2)
                .map(|p| super::spectra::blackbody(p[0]).map(|c| c * p[1]))
                .collect(),
            ("blackbody", _) => return Err(err("expected [temperature scale] pairs".into())),
            (_, Some(v)) if v.len() >= 2 && v.len() % 2 == 0 => {
                let (l, x): (Vec<f64>, Vec<f64>) = v.chunks_exact(2).map(|p| (p[0], p[1])).unzip();
                vec![super::spectra::from_sampled(&l, &x)]
            }
            (_, Some(_)) => return Err(err("expected wavelength/value pairs".into())),
            (_, None) => {
                let base = self.files[0].parent().unwrap_or(Path::new("."));
                raw.iter()
                    .map(|t| match t {
                        Tok::Str(name) => super::spectra::read_spd(&base.join(name))
                            .map(|(l, x)| super::spectra::from_sampled(&l, &x))
                            .map_err(err),
                        _ => Err(err("expected numbers or file names".into())),
                    })
                    .collect::<Result<_>>()?
            }
        };
        Ok(rgb.into_iter().flatten().collect())
    }
}

impl Params {
    pub(super) fn find(&self, name: &str) -> Option<&Param> {
        let p = self.items.iter().find(|p| p.name == name)?;
        p.used.set(true);
        Some(p)
    }

    pub(super) fn err(&self, msg: String) -> Error {
        Error::msg(format!("{}: {}: {msg}", self.at, self.what))
    }

    /// A list of vertex indices: whole numbers >= 0 (pbrt's "integer" values are read as
    /// numbers, so a negative or fractional entry would otherwise be cast silently).
    pub(super) fn indices(&self, name: &str) -> Result<Option<Vec<usize>>> {
        let Some(v) = self.nums(name)? else {
            return Ok(None);
        };
        v.iter()
            .enumerate()
            .map(|(k, &x)| {
                if x >= 0.0 && x.fract() == 0.0 && x < u32::MAX as f64 {
                    Ok(x as usize)
                } else {
                    Err(self.err(format!(
                        "\"integer {name}\" entry {k} is {x}, not a vertex index (a whole number >= 0)"
                    )))
                }
            })
            .collect::<Result<Vec<_>>>()
            .map(Some)
    }

    pub(super) fn nums(&self, name: &str) -> Result<Option<Vec<f64>>> {
        match self.find(name) {
            None => Ok(None),
            Some(Param {
                values: Values::Nums(v),
                ty,
                ..
            }) if ty != "texture" => Ok(Some(v.clone())),
            Some(p) => Err(self.err(format!(
                "\"{} {name}\" is not supported here (textures are not)",
                p.ty
            ))),
        }
    }

    pub(super) fn float(&self, name: &str, default: f64) -> Result<f64> {
        match self.nums(name)? {
            None => Ok(default),
            Some(v) if v.len() == 1 => Ok(v[0]),
            Some(_) => Err(self.err(format!("\"{name}\": expected one value"))),
        }
    }

    pub(super) fn triple(&self, name: &str, default: [f64; 3]) -> Result<[f64; 3]> {
        match self.nums(name)? {
            None => Ok(default),
            Some(v) if v.len() == 3 => Ok([v[0], v[1], v[2]]),
            Some(v) if v.len() == 1 => Ok([v[0]; 3]),
            Some(_) => Err(self.err(format!("\"{name}\": expected 3 values"))),
        }
    }

    /// A spectrum as pbrt-v3 finds one: `rgb` or `color` (spectra and blackbodies are read as
    /// rgb) with three numbers. A value of another type or count is not found: the default,
    /// and the parameter left unread, for the unused-parameter warning (file:line).
    pub(super) fn spectrum(&self, name: &str, default: [f64; 3]) -> Result<[f64; 3]> {
        Ok(self.opt_spectrum(name)?.unwrap_or(default))
    }

    /// [`Params::spectrum`] without a default: `None` where pbrt-v3 finds none.
    pub(super) fn opt_spectrum(&self, name: &str) -> Result<Option<[f64; 3]>> {
        match self.items.iter().find(|q| q.name == name) {
            Some(q) if q.is_spectrum() => Ok(Some(self.triple(name, [0.0; 3])?)),
            _ => Ok(None),
        }
    }

    pub(super) fn string(&self, name: &str) -> Option<String> {
        match self.find(name) {
            Some(Param {
                values: Values::Strs(v),
                ..
            }) => v.first().cloned(),
            _ => None,
        }
    }

    pub(super) fn bool(&self, name: &str, default: bool) -> bool {
        match self.find(name) {
            Some(Param {
                values: Values::Bools(v),
                ..
            }) => v.first().copied().unwrap_or(default),
            _ => default,
        }
    }

    /// Warnings for parameters nobody read (none of them can change the picture: those that can
    /// are read and refused where they are handled).
    pub(super) fn unused(&self, warnings: &mut Vec<String>, why: &str) {
        for p in self.items.iter().filter(|p| !p.used.get()) {
            warnings.push(format!(
                "{}: {}: parameter \"{} {}\" ignored ({why})",
                self.at, self.what, p.ty, p.name
            ));
        }
    }
}
