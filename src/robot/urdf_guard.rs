//! What a URDF must satisfy beyond being XML that `urdf-rs` reads: bounded size and depth
//! before it is parsed (the XML parsers below it recurse and build a whole tree), no
//! DOCTYPE (no entity expansion), and after parsing the numbers a controller relies on:
//! unique names, finite and plausible origins, limits that are present and not negative.

use super::model::ModelError;

/// URDFs larger than this are refused before parsing (a 6-axis arm's is a few tens of kB).
pub const MAX_URDF_BYTES: usize = 4 << 20;
/// Deepest element nesting accepted (a URDF nests four or five deep).
pub const MAX_XML_DEPTH: usize = 64;
/// Elements a URDF may have (start tags): about 30 times the 2,000-joint arm a tester's
/// round had check read fine. The XML reader holds some 650 bytes an element: a tester's
/// 4 MiB of `<x/>` took 650 MB to read; this bounds it at about 65 MB.
pub const MAX_XML_ELEMENTS: usize = 100_000;
/// A joint origin farther than this from its parent link (m) is not an arm.
pub const MAX_ORIGIN_M: f64 = 100.0;

/// Size, depth and DOCTYPE checks on the raw text, in one linear pass.
pub fn check_text(text: &str) -> Result<(), ModelError> {
    if text.len() > MAX_URDF_BYTES {
        return Err(ModelError::Limit(format!(
            "the URDF is {} bytes; the limit is {MAX_URDF_BYTES} bytes",
            text.len()
        )));
    }
    let b = text.as_bytes();
    let mut depth = 0usize;
    let mut elements = 0usize;
    let mut i = 0;
    while let Some(off) = b[i..].iter().position(|&c| c == b'<') {
        i += off;
        let rest = &b[i..];
        let skip_to = |end: &[u8]| find(rest, end).map(|e| i + e + end.len());
        let next = if rest.starts_with(b"<!--") {
            skip_to(b"-->")
        } else if rest.starts_with(b"<![CDATA[") {
            skip_to(b"]]>")
        } else if rest.starts_with(b"<?") {
            skip_to(b"?>")
        } else if rest.starts_with(b"<!") {
            return Err(ModelError::Limit(
                "the URDF has a DOCTYPE or entity declaration, which Tactus does not read".into(),
            ));
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            skip_to(b">")
        } else {
            let end = tag_end(rest).map(|e| i + e);
            elements += 1;
            if elements > MAX_XML_ELEMENTS {
                return Err(ModelError::Limit(format!(
                    "the URDF has more than {MAX_XML_ELEMENTS} elements; an arm needs a few hundred"
                )));
            }
            if let Some(e) = end {
                if b[e - 1] != b'/' {
                    depth += 1;
                    if depth > MAX_XML_DEPTH {
                        return Err(ModelError::Limit(format!(
                            "the URDF's elements nest deeper than {MAX_XML_DEPTH} levels"
                        )));
                    }
                }
            }
            end.map(|e| e + 1)
        };
        match next {
            Some(n) => i = n,
            // An unclosed tag: the XML parser reports it.
            None => return Ok(()),
        }
    }
    Ok(())
}

/// Offset of the `>` that ends the tag starting `rest`, skipping quoted attribute values.
fn tag_end(rest: &[u8]) -> Option<usize> {
    let mut quote: Option<u8> = None;
    for (k, &c) in rest.iter().enumerate().skip(1) {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, b'"' | b'\'') => quote = Some(c),
            (None, b'>') => return Some(k),
            _ => {}
        }
    }
    None
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// The parsed robot: unique link and joint names, plausible joint origins, and every
/// revolute or prismatic joint with a `<limit>` whose effort and velocity are positive.
pub fn check_robot(urdf: &urdf_rs::Robot) -> Result<(), ModelError> {
    let mut links = std::collections::HashSet::new();
    for l in &urdf.links {
        if !links.insert(l.name.as_str()) {
            return Err(ModelError::Duplicate {
                what: "link",
                name: l.name.clone(),
            });
        }
    }
    let mut joints = std::collections::HashSet::new();
    for j in &urdf.joints {
        if !joints.insert(j.name.as_str()) {
            return Err(ModelError::Duplicate {
                what: "joint",
                name: j.name.clone(),
            });
        }
        let xyz = j.origin.xyz.0;
        if xyz.iter().all(|v| v.is_finite()) && xyz.iter().map(|v| v * v).sum::<f64>().sqrt() > MAX_ORIGIN_M {
            return Err(ModelError::Limit(format!(
                "joint `{}` has its origin {:.3e} m from its parent link; the limit is {MAX_ORIGIN_M} m",
                j.name,
                xyz.iter().map(|v| v * v).sum::<f64>().sqrt()
            )));
        }
        let limited = matches!(
            j.joint_type,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic
        );
        let l = &j.limit;
        for (what, v) in [("effort", l.effort), ("velocity", l.velocity)] {
            if v < 0.0 {
                return Err(ModelError::Limit(format!(
                    "joint `{}` has a negative {what} limit ({v})",
                    j.name
                )));
            }
        }
        if limited && l.effort == 0.0 && l.velocity == 0.0 && l.lower == 0.0 && l.upper == 0.0 {
            return Err(ModelError::Limit(format!(
                "joint `{}` is {} but has no `<limit>`: its effort and velocity limits are needed",
                j.name,
                if matches!(j.joint_type, urdf_rs::JointType::Revolute) {
                    "revolute"
                } else {
                    "prismatic"
                }
            )));
        }
        if limited && (l.effort == 0.0 || l.velocity == 0.0) {
            return Err(ModelError::Limit(format!(
                "joint `{}` has a zero {} limit: it could not move",
                j.name,
                if l.effort == 0.0 { "effort" } else { "velocity" }
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_counts_elements_not_comments_or_quoted_brackets() {
        let many = format!("<robot name=\"r\">{}</robot>", "<x/>".repeat(MAX_XML_ELEMENTS));
        assert!(matches!(check_text(&many), Err(ModelError::Limit(m)) if m.contains("elements")));
        let enough = format!("<robot name=\"r\">{}</robot>", "<x/>".repeat(MAX_XML_ELEMENTS - 1));
        assert!(check_text(&enough).is_ok());
        let deep = "<a>".repeat(MAX_XML_DEPTH + 1);
        assert!(check_text(&deep).is_err());
        let flat = format!("<!-- {deep} --><r x=\"<a>\"/><b></b>").repeat(100);
        assert!(check_text(&flat).is_ok());
        assert!(check_text("<!DOCTYPE r [<!ENTITY a \"b\">]><r/>").is_err());
    }
}
