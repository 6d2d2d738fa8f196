//! What each line costs on Pixel-Planes 5, for inlay hints: the optimized program compiled
//! by the IGC backend, each command's cycles given to the T-code it came from (to the
//! outermost macro call, for a macro's T-codes).

use crate::ide::Analysis;
use tcir::debug::SourceSpan;

/// The cycles of one pass by source span; none where the program has errors or does not
/// fit the machine (the command line says why).
pub fn cycles(a: &Analysis) -> Vec<(SourceSpan, u64)> {
    let Some(program) = &a.compilation.program else { return Vec::new() };
    let analyzed = tcir::Analyzed::optimized(program);
    let options = backend_igc::Options { check: false, ..backend_igc::Options::default() };
    let Ok(compiled) = backend_igc::compile(&analyzed, &options) else { return Vec::new() };
    let p: &tcir::Program = &analyzed.program;
    let mut out: Vec<(SourceSpan, u64)> = Vec::new();
    for (source, cycles) in compiled.source.iter().zip(compiled.cycles_by_command()) {
        let Some(origin) = source.and_then(|v| p.debug.origin(v)) else { continue };
        let span = origin.expansion.first().map_or(origin.span, |(_, call)| *call);
        match out.last_mut() {
            Some((s, c)) if *s == span => *c += cycles,
            _ => out.push((span, cycles)),
        }
    }
    out
}
