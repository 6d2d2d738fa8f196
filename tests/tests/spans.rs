//! Every instruction knows the T-code and source line it came from, through macros, and
//! every parameter the literals it came from; the optimizer keeps them.

use codespan_reporting::files::Files as _;

const MACROS: &str = "macro twice d, s\n  add d, s, s\nendmacro\n";

const MAIN: &str = "include \"lib.tc\"\nparam k = 0.5\n  mul R, U; k\n  twice S, R\n  add D_Red, S; k\n";

fn line(c: &tcasm::Compilation, span: &tcir::debug::SourceSpan) -> (String, usize) {
    let name = c.files.name(span.file as usize).expect("a file");
    let line = c.files.line_index(span.file as usize, span.start as usize).expect("a line") + 1;
    (name, line)
}

#[test]
fn instructions_name_their_t_code_and_line_through_macros() {
    let c = tcasm::compile_str("main.tc", MAIN, &[("lib.tc", MACROS)]);
    assert!(c.diagnostics.is_empty(), "{}", c.rendered());
    let p = c.program.as_ref().expect("a program");
    for optimized in [false, true] {
        let q = if optimized { tcir::passes::optimize(p) } else { p.clone() };
        let out = q.output("D_Red").expect("written").value;
        let o = q.debug.origin(out).expect("the output's origin");
        assert_eq!(
            (o.tcode.as_str(), line(&c, &o.span)),
            ("add", ("main.tc".into(), 5)),
            "optimized {optimized}"
        );
        // The doubling inside the macro: the macro's line, and the call.
        let doubled = q
            .insts
            .keys()
            .find(|&v| q.debug.origin(v).is_some_and(|o| !o.expansion.is_empty()))
            .expect("an instruction from the macro");
        let o = q.debug.origin(doubled).expect("known");
        assert_eq!(line(&c, &o.span), ("lib.tc".into(), 2), "optimized {optimized}");
        assert_eq!(o.expansion.len(), 1);
        assert_eq!(o.expansion[0].0, "twice");
        assert_eq!(line(&c, &o.expansion[0].1), ("main.tc".into(), 4));
        // Every instruction has an origin.
        for i in 0..q.insts.len() {
            assert!(q.debug.origin(tcir::Value::from_u32(i as u32)).is_some(), "v{i} has no origin\n{q}");
        }
    }
}

#[test]
fn parameters_know_their_literals() {
    let c = tcasm::compile_str("main.tc", MAIN, &[("lib.tc", MACROS)]);
    let p = c.program.as_ref().expect("a program");
    let k = p.param_id("k").expect("declared");
    // Where its value is written, once however often it is used.
    let lines: Vec<(String, usize)> = p.debug.params[k].iter().map(|s| line(&c, s)).collect();
    assert_eq!(lines, [("main.tc".into(), 2)]);
    let text = &MAIN[p.debug.params[k][0].start as usize..p.debug.params[k][0].end as usize];
    assert_eq!(text, "0.5");
    // An unnamed literal is its own parameter, written where it is used.
    let text = "  mul D_Red, U; 0.25\n";
    let c = tcasm::compile_str("t.tc", text, &[]);
    let p = c.program.as_ref().expect("a program");
    let spans = &p.debug.params[tcir::ir::ParamId::from_u32(0)];
    assert_eq!(spans.len(), 1);
    assert_eq!(&text[spans[0].start as usize..spans[0].end as usize], "0.25");
}
