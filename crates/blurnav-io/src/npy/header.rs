//! The `.npy` header: a Python dict literal, parsed by a small hand-written
//! parser (the format defines it as `ast.literal_eval` input; no crate in
//! the workspace parses Python literals, and we need only a handful of forms).

/// A Python literal.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Lit {
    Str(String),
    Int(i64),
    Bool(bool),
    /// A list or tuple.
    Seq(Vec<Lit>),
    Dict(Vec<(Lit, Lit)>),
}

/// Deepest nesting accepted (a real header nests three levels).
const MAX_DEPTH: usize = 8;

pub(crate) fn parse(s: &str) -> Result<Lit, String> {
    let mut p = Parser {
        s: s.as_bytes(),
        i: 0,
    };
    let v = p.value(0)?;
    p.ws();
    if p.i != p.s.len() {
        return Err(format!("unexpected text at header character {}", p.i));
    }
    Ok(v)
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn ws(&mut self) {
        while self.s.get(self.i).is_some_and(|b| b.is_ascii_whitespace()) {
            self.i += 1;
        }
    }

    fn value(&mut self, depth: usize) -> Result<Lit, String> {
        if depth > MAX_DEPTH {
            return Err("header nests too deeply".into());
        }
        self.ws();
        let at = self.i;
        match self.s.get(self.i).copied() {
            Some(q @ (b'\'' | b'"')) => {
                self.i += 1;
                let start = self.i;
                while self.s.get(self.i).is_some_and(|&b| b != q) {
                    self.i += 1;
                }
                if self.i >= self.s.len() {
                    return Err(format!("unterminated string at header character {at}"));
                }
                let text = String::from_utf8_lossy(&self.s[start..self.i]).into_owned();
                self.i += 1;
                Ok(Lit::Str(text))
            }
            Some(open @ (b'(' | b'[')) => {
                let close = if open == b'(' { b')' } else { b']' };
                self.i += 1;
                let mut items = Vec::new();
                loop {
                    self.ws();
                    if self.s.get(self.i) == Some(&close) {
                        self.i += 1;
                        return Ok(Lit::Seq(items));
                    }
                    items.push(self.value(depth + 1)?);
                    self.ws();
                    match self.s.get(self.i) {
                        Some(b',') => self.i += 1,
                        Some(&c) if c == close => {}
                        _ => return Err(format!("expected ',' at header character {}", self.i)),
                    }
                }
            }
            Some(b'{') => {
                self.i += 1;
                let mut items = Vec::new();
                loop {
                    self.ws();
                    if self.s.get(self.i) == Some(&b'}') {
                        self.i += 1;
                        return Ok(Lit::Dict(items));
                    }
                    let k = self.value(depth + 1)?;
                    self.ws();
                    if self.s.get(self.i) != Some(&b':') {
                        return Err(format!("expected ':' at header character {}", self.i));
                    }
                    self.i += 1;
                    let v = self.value(depth + 1)?;
                    items.push((k, v));
                    self.ws();
                    match self.s.get(self.i) {
                        Some(b',') => self.i += 1,
                        Some(b'}') => {}
                        _ => return Err(format!("expected ',' at header character {}", self.i)),
                    }
                }
            }
            Some(b) if b.is_ascii_digit() || b == b'-' => {
                let start = self.i;
                self.i += 1;
                while self.s.get(self.i).is_some_and(|b| b.is_ascii_digit()) {
                    self.i += 1;
                }
                // Python 2 headers may write longs as `17L`.
                if self.s.get(self.i) == Some(&b'L') {
                    self.i += 1;
                }
                let text = String::from_utf8_lossy(&self.s[start..self.i]);
                text.trim_end_matches('L')
                    .parse()
                    .map(Lit::Int)
                    .map_err(|_| format!("bad integer {text:?} at header character {start}"))
            }
            _ if self.s[self.i..].starts_with(b"True") => {
                self.i += 4;
                Ok(Lit::Bool(true))
            }
            _ if self.s[self.i..].starts_with(b"False") => {
                self.i += 5;
                Ok(Lit::Bool(false))
            }
            _ => Err(format!("unexpected character at header character {at}")),
        }
    }
}

/// A scalar field type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    Int,
    Uint,
    Float,
    Bool,
    /// Raw bytes (`V`, `S`): padding.
    Void,
}

/// One field of the record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Field {
    pub(crate) name: String,
    pub(crate) kind: Kind,
    pub(crate) size: usize,
    pub(crate) big_endian: bool,
    pub(crate) offset: usize,
}

/// Parse a dtype string such as `<i8`, `|b1`, `?`, `>f4`, `V4`.
pub(crate) fn parse_dtype(s: &str) -> Result<(Kind, usize, bool), String> {
    let b = s.as_bytes();
    let (big, rest) = match b.first() {
        Some(b'<' | b'=' | b'|') => (false, &s[1..]),
        Some(b'>' | b'!') => (true, &s[1..]),
        _ => (false, s),
    };
    if rest == "?" {
        return Ok((Kind::Bool, 1, false));
    }
    let mut chars = rest.chars();
    let kind = match chars.next() {
        Some('i') => Kind::Int,
        Some('u') => Kind::Uint,
        Some('f') => Kind::Float,
        Some('b') => Kind::Bool,
        Some('V' | 'S') => Kind::Void,
        _ => return Err(format!("unsupported dtype {s:?}")),
    };
    let size: usize = chars
        .as_str()
        .parse()
        .map_err(|_| format!("bad dtype size in {s:?}"))?;
    let ok = match kind {
        Kind::Int | Kind::Uint => matches!(size, 1 | 2 | 4 | 8),
        Kind::Float => matches!(size, 4 | 8),
        Kind::Bool => size == 1,
        Kind::Void => (1..=1 << 16).contains(&size),
    };
    if !ok {
        return Err(format!("unsupported dtype {s:?}"));
    }
    Ok((kind, size, big))
}

/// The parts of the header dict we use.
#[derive(Debug)]
pub(crate) struct Header {
    pub(crate) fields: Vec<Field>,
    pub(crate) record_bytes: usize,
    pub(crate) count: u64,
}

pub(crate) fn interpret(dict: &Lit) -> Result<Header, String> {
    let Lit::Dict(items) = dict else {
        return Err("header is not a dict".into());
    };
    let get = |key: &str| {
        items
            .iter()
            .find(|(k, _)| matches!(k, Lit::Str(s) if s == key))
            .map(|(_, v)| v)
    };
    let descr = get("descr").ok_or("header has no 'descr'")?;
    let shape = get("shape").ok_or("header has no 'shape'")?;
    let Lit::Seq(descr) = descr else {
        return Err(format!(
            "'descr' is {descr:?}: a plain array, not a structured one with fields t, x, y, p"
        ));
    };
    let mut fields = Vec::new();
    let mut offset = 0usize;
    for d in descr {
        let Lit::Seq(parts) = d else {
            return Err(format!("bad 'descr' entry {d:?}"));
        };
        match &parts[..] {
            [Lit::Str(name), Lit::Str(ty)] => {
                let (kind, size, big_endian) = parse_dtype(ty)?;
                fields.push(Field {
                    name: name.clone(),
                    kind,
                    size,
                    big_endian,
                    offset,
                });
                offset = offset.checked_add(size).ok_or("record too large")?;
            }
            _ => {
                return Err(format!(
                    "unsupported 'descr' entry {d:?} (sub-arrays and nesting are not supported)"
                ));
            }
        }
    }
    // Records must fit the decoder's 256 KiB read buffer many times over.
    if offset == 0 || offset > 1 << 16 {
        return Err(format!("record size {offset} bytes is out of range"));
    }
    let count = match shape {
        Lit::Seq(dims) => match &dims[..] {
            [Lit::Int(n)] if *n >= 0 => *n as u64,
            _ => return Err(format!("shape {shape:?}: only 1-D arrays are supported")),
        },
        _ => return Err(format!("bad shape {shape:?}")),
    };
    Ok(Header {
        fields,
        record_bytes: offset,
        count,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_numpy_header() {
        let h = "{'descr': [('x', '<i2'), ('y', '<i2'), ('t', '<i8'), ('p', '|b1')], 'fortran_order': False, 'shape': (17,), }";
        let hdr = interpret(&parse(h).expect("parse")).expect("interpret");
        assert_eq!(hdr.count, 17);
        assert_eq!(hdr.record_bytes, 13);
        assert_eq!(hdr.fields[2].offset, 4);
        assert_eq!(hdr.fields[3].kind, Kind::Bool);
        assert!(parse("{'a': ((((((((((1))))))))))}").is_err());
        assert!(parse("{'a': 'x").is_err());
        assert!(interpret(&parse("{'descr': '<f8', 'shape': (3, 4)}").expect("p")).is_err());
    }
}
