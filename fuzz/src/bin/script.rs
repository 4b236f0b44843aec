//! Fuzz target: script bytes → parse → check → compile, with the bundled rpy6 arm available
//! as `robots/rpy6.urdf`. A panic, a span outside the input or a plan that does not
//! serialise is a finding.

use tactus::diag::SourceFile;
use tactus::plan::MemoryLoader;

const RPY6: &str = include_str!("../../../programs/robots/rpy6.urdf");

fn main() {
    let loader = MemoryLoader::new().with("robots/rpy6.urdf", RPY6).with("rpy6.urdf", RPY6);
    afl::fuzz!(|data: &[u8]| {
        let Ok(text) = std::str::from_utf8(data) else { return };
        let src = SourceFile::new("fuzz.tact", text);
        let (plan, diags) = tactus::plan::compile(&src, &loader);
        for d in &diags {
            let inside = |s: tactus::diag::Span| s.start <= s.end && s.end <= src.text.len();
            assert!(inside(d.span), "span {:?} outside {} bytes", d.span, src.text.len());
            assert!(d.secondary.iter().all(|l| inside(l.span)));
            let _ = d.render(&src);
        }
        assert_eq!(plan.is_some(), !diags.iter().any(|d| d.is_error()));
        if let Some(plan) = plan {
            assert!(serde_json::to_string(&plan).is_ok());
        }
    });
}
