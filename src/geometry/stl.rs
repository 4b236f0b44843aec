//! STL, binary and ASCII. A binary STL is an 80-byte header, a 4-byte triangle count and
//! 50 bytes per triangle; the count is checked against the file's length before anything
//! is read, so a lying header cannot make us allocate or read past the end. The stored
//! normals are ignored (the winding decides, and is repaired if inconsistent).

use super::mesh::{text_lines, too_many, unexpected, MeshError, MeshErrorKind, Welder, MAX_TRIANGLES};

const HEADER: usize = 84;
const RECORD: usize = 50;

pub(super) fn parse(bytes: &[u8], w: &mut Welder) -> Result<(), MeshError> {
    let count = (bytes.len() >= HEADER).then(|| u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]));
    // A binary file whose header happens to start with `solid` still has the exact length.
    if let Some(n) = count {
        if HEADER as u64 + RECORD as u64 * u64::from(n) == bytes.len() as u64 {
            return binary(bytes, n as usize, w);
        }
    }
    // An ASCII STL saved by an editor that writes a UTF-8 byte order mark, or by an
    // exporter that writes its keywords in capitals (`SOLID`, `FACET NORMAL`), is still one
    // (a tester's was read as a binary STL of 540 million triangles).
    let text = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let text_start = text.iter().position(|b| !b.is_ascii_whitespace()).unwrap_or(text.len());
    if text[text_start..]
        .get(..5)
        .is_some_and(|k| k.eq_ignore_ascii_case(b"solid"))
    {
        return ascii(text, w);
    }
    match count {
        None => Err(MeshError::new(
            MeshErrorKind::Truncated,
            format!(
                "the file is {} bytes: too short for a binary STL (84 bytes of header and count) and not an ASCII STL (which starts with `solid`)",
                bytes.len()
            ),
        )),
        Some(n) if n as usize > MAX_TRIANGLES => Err(too_many(n as usize)),
        Some(n) => {
            let want = HEADER as u64 + RECORD as u64 * u64::from(n);
            let (kind, what) = if (bytes.len() as u64) < want {
                (MeshErrorKind::Truncated, "truncated")
            } else {
                (MeshErrorKind::HeaderMismatch, "longer than its header says")
            };
            Err(MeshError::new(
                kind,
                format!(
                    "binary STL {what}: the header (byte 80) counts {n} triangles, which take {want} bytes, but the file has {}",
                    bytes.len()
                ),
            ))
        }
    }
}

fn binary(bytes: &[u8], n: usize, w: &mut Welder) -> Result<(), MeshError> {
    if n > MAX_TRIANGLES {
        return Err(too_many(n));
    }
    for (i, rec) in bytes[HEADER..].chunks_exact(RECORD).enumerate() {
        let f = |k: usize| {
            let o = 12 + 4 * k;
            f64::from(f32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]))
        };
        let at = || format!("triangle {} (byte {})", i + 1, HEADER + RECORD * i);
        let corner = |c: usize| Welder::point([f(3 * c), f(3 * c + 1), f(3 * c + 2)], &at);
        w.triangle([corner(0)?, corner(1)?, corner(2)?])?;
    }
    Ok(())
}

/// `solid NAME`, then facets of `facet normal i j k` / `outer loop` / three `vertex x y z`
/// / `endloop` / `endfacet`, then `endsolid`, the keywords in any case. Anything else is a
/// syntax error at its line and column.
fn ascii(bytes: &[u8], w: &mut Welder) -> Result<(), MeshError> {
    let mut expect = Expect::Solid;
    let mut corners = [[0.0; 3]; 3];
    let mut k = 0;
    for item in text_lines(bytes) {
        let (line_no, line) = item?;
        let mut tokens = line.split_ascii_whitespace();
        let Some(word) = tokens.next() else { continue };
        let bad = |tok: &str, wanted: &str| unexpected(line_no, line, tok, wanted);
        let keyword = |want: &[&str], tokens: &mut std::str::SplitAsciiWhitespace, first: &str| {
            if !first.eq_ignore_ascii_case(want[0]) {
                return Err(bad(first, &format!("`{}`", want.join(" "))));
            }
            for &next in &want[1..] {
                match tokens.next() {
                    Some(t) if t.eq_ignore_ascii_case(next) => {}
                    Some(t) => return Err(bad(t, &format!("`{next}`"))),
                    None => return Err(bad(line.trim_end(), &format!("`{}`", want.join(" ")))),
                }
            }
            Ok(())
        };
        // The next state, and whether the line must end here (names after `solid` and
        // `endsolid` are free text).
        let (next, strict) = match expect {
            Expect::Solid | Expect::End => {
                keyword(&["solid"], &mut tokens, word)?;
                (Expect::Facet, false)
            }
            Expect::Facet if word.eq_ignore_ascii_case("endsolid") => (Expect::End, false),
            Expect::Facet => {
                keyword(&["facet", "normal"], &mut tokens, word)?;
                numbers(&mut tokens, line, line_no, &bad)?;
                (Expect::Loop, true)
            }
            Expect::Loop => {
                keyword(&["outer", "loop"], &mut tokens, word)?;
                (Expect::Vertex, true)
            }
            Expect::Vertex => {
                keyword(&["vertex"], &mut tokens, word)?;
                let p = numbers(&mut tokens, line, line_no, &bad)?;
                let at = || format!("line {line_no}");
                corners[k] = Welder::point(p, &at)?;
                k += 1;
                if k == 3 {
                    k = 0;
                    (Expect::EndLoop, true)
                } else {
                    (Expect::Vertex, true)
                }
            }
            Expect::EndLoop => {
                keyword(&["endloop"], &mut tokens, word)?;
                (Expect::EndFacet, true)
            }
            Expect::EndFacet => {
                keyword(&["endfacet"], &mut tokens, word)?;
                w.triangle(corners)?;
                (Expect::Facet, true)
            }
        };
        if let (true, Some(t)) = (strict, tokens.next()) {
            return Err(bad(t, "the end of the line"));
        }
        expect = next;
    }
    match expect {
        Expect::End => Ok(()),
        Expect::Solid => Err(MeshError::new(MeshErrorKind::Empty, "the file holds only white space")),
        _ => Err(MeshError::new(
            MeshErrorKind::Truncated,
            format!(
                "ASCII STL truncated: the file ends inside a facet or before `endsolid` (expected {})",
                expect.what()
            ),
        )),
    }
}

/// Three numbers from the rest of a line.
fn numbers(
    tokens: &mut std::str::SplitAsciiWhitespace,
    line: &str,
    line_no: usize,
    bad: &dyn Fn(&str, &str) -> MeshError,
) -> Result<[f64; 3], MeshError> {
    let mut p = [0.0; 3];
    for x in &mut p {
        let t = tokens.next().ok_or_else(|| {
            MeshError::new(
                MeshErrorKind::Syntax,
                format!(
                    "line {line_no}, column {}: expected three numbers",
                    line.trim_end().len() + 1
                ),
            )
        })?;
        *x = t.parse::<f64>().map_err(|_| bad(t, "a number"))?;
    }
    Ok(p)
}

#[derive(Clone, Copy, Debug)]
enum Expect {
    Solid,
    Facet,
    Loop,
    Vertex,
    EndLoop,
    EndFacet,
    End,
}

impl Expect {
    fn what(self) -> &'static str {
        match self {
            Expect::Solid => "`solid`",
            Expect::Facet => "`facet normal` or `endsolid`",
            Expect::Loop => "`outer loop`",
            Expect::Vertex => "`vertex`",
            Expect::EndLoop => "`endloop`",
            Expect::EndFacet => "`endfacet`",
            Expect::End => "nothing",
        }
    }
}
