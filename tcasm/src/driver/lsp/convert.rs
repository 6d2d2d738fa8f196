//! The front end's answers ([`crate::ide`]) in the protocol's types.

use super::name_url;
use super::text::{Encoding, Lines};
use crate::diag::{FileId, Loc};
use crate::ide::index::Kind;
use crate::ide::{self, Analysis, CompletionKind, Highlight, ROOT};
use codespan_reporting::diagnostic::{LabelStyle, Severity};
use lsp_types as lsp;
use lsp_types::Url;

/// The position encoding: UTF-8 where the client offers it (no conversion), else UTF-16,
/// the protocol's default.
pub fn encoding(params: &lsp::InitializeParams) -> Encoding {
    let offered = params.capabilities.general.as_ref().and_then(|g| g.position_encodings.as_ref());
    if offered.is_some_and(|list| list.contains(&lsp::PositionEncodingKind::UTF8)) {
        Encoding::Utf8
    } else {
        Encoding::Utf16
    }
}

/// The semantic token types, indexed by [`token_type`].
const TOKEN_TYPES: &[lsp::SemanticTokenType] = &[
    lsp::SemanticTokenType::FUNCTION,
    lsp::SemanticTokenType::KEYWORD,
    lsp::SemanticTokenType::MACRO,
    lsp::SemanticTokenType::VARIABLE,
    lsp::SemanticTokenType::PARAMETER,
    lsp::SemanticTokenType::PROPERTY,
    lsp::SemanticTokenType::ENUM_MEMBER,
    lsp::SemanticTokenType::NUMBER,
    lsp::SemanticTokenType::STRING,
    lsp::SemanticTokenType::COMMENT,
];

const TOKEN_MODIFIERS: &[lsp::SemanticTokenModifier] =
    &[lsp::SemanticTokenModifier::READONLY, lsp::SemanticTokenModifier::DEFAULT_LIBRARY];
const READONLY: u32 = 1;
const LIBRARY: u32 = 2;

/// A highlight's token type and modifiers: registers by kind (inputs read-only and
/// built in, outputs built in, scratch plain), T-codes built-in functions.
fn token_type(h: Highlight) -> (u32, u32) {
    match h {
        Highlight::TCode => (0, LIBRARY),
        Highlight::Conditional | Highlight::Directive => (1, 0),
        Highlight::Macro => (2, 0),
        Highlight::Input => (3, READONLY | LIBRARY),
        Highlight::Output => (3, LIBRARY),
        Highlight::Scratch => (3, 0),
        Highlight::MacroParam => (4, 0),
        Highlight::Param => (5, 0),
        Highlight::Const => (6, READONLY),
        Highlight::Number => (7, 0),
        Highlight::Str => (8, 0),
        Highlight::Comment => (9, 0),
    }
}

pub fn capabilities(encoding: Encoding) -> lsp::ServerCapabilities {
    lsp::ServerCapabilities {
        position_encoding: Some(match encoding {
            Encoding::Utf8 => lsp::PositionEncodingKind::UTF8,
            Encoding::Utf16 => lsp::PositionEncodingKind::UTF16,
        }),
        text_document_sync: Some(lsp::TextDocumentSyncCapability::Options(lsp::TextDocumentSyncOptions {
            open_close: Some(true),
            change: Some(lsp::TextDocumentSyncKind::INCREMENTAL),
            save: Some(lsp::TextDocumentSyncSaveOptions::SaveOptions(lsp::SaveOptions {
                include_text: Some(true),
            })),
            ..Default::default()
        })),
        hover_provider: Some(lsp::HoverProviderCapability::Simple(true)),
        completion_provider: Some(lsp::CompletionOptions {
            trigger_characters: Some(vec![";".into(), ",".into(), "\"".into(), " ".into()]),
            ..Default::default()
        }),
        definition_provider: Some(lsp::OneOf::Left(true)),
        references_provider: Some(lsp::OneOf::Left(true)),
        document_symbol_provider: Some(lsp::OneOf::Left(true)),
        semantic_tokens_provider: Some(lsp::SemanticTokensServerCapabilities::SemanticTokensOptions(
            lsp::SemanticTokensOptions {
                legend: lsp::SemanticTokensLegend {
                    token_types: TOKEN_TYPES.to_vec(),
                    token_modifiers: TOKEN_MODIFIERS.to_vec(),
                },
                full: Some(lsp::SemanticTokensFullOptions::Bool(true)),
                range: Some(false),
                ..Default::default()
            },
        )),
        document_formatting_provider: Some(lsp::OneOf::Left(true)),
        code_action_provider: Some(lsp::CodeActionProviderCapability::Options(lsp::CodeActionOptions {
            code_action_kinds: Some(vec![lsp::CodeActionKind::QUICKFIX]),
            ..Default::default()
        })),
        inlay_hint_provider: Some(lsp::OneOf::Left(true)),
        document_highlight_provider: Some(lsp::OneOf::Left(true)),
        rename_provider: Some(lsp::OneOf::Right(lsp::RenameOptions {
            prepare_provider: Some(true),
            work_done_progress_options: Default::default(),
        })),
        ..Default::default()
    }
}

fn url_of(a: &Analysis, file: FileId) -> Option<Url> {
    name_url(a.compilation.files.get(file).ok()?.name())
}

fn location(a: &Analysis, enc: Encoding, loc: &Loc) -> Option<lsp::Location> {
    let lines = Lines::new(a.text(loc.file), enc);
    Some(lsp::Location { uri: url_of(a, loc.file)?, range: lines.range(&loc.span) })
}

/// Where in the root file an included file was read: its `include` line, through includes.
fn include_site(a: &Analysis, mut file: FileId) -> Option<std::ops::Range<usize>> {
    for _ in 0..64 {
        let (loc, _) = a.compilation.includes.iter().find(|(_, t)| *t == Some(file))?;
        if loc.file == ROOT {
            return Some(loc.span.clone());
        }
        file = loc.file;
    }
    None
}

/// The root file's diagnostics. One whose place is in another file (a macro's body, an
/// included file) is shown where the root file leads to it (the macro call, the include),
/// with its own place as related information.
pub fn diagnostics(a: &Analysis, enc: Encoding) -> Vec<lsp::Diagnostic> {
    let lines = Lines::new(a.text(ROOT), enc);
    let mut out = Vec::new();
    for d in &a.compilation.diagnostics {
        let primary = d.labels.iter().find(|l| l.style == LabelStyle::Primary).or(d.labels.first());
        let mut related = Vec::new();
        let span = match primary {
            None => 0..0,
            Some(p) if p.file_id == ROOT => p.range.clone(),
            Some(p) => {
                let here = d
                    .labels
                    .iter()
                    .find(|l| l.file_id == ROOT)
                    .map(|l| l.range.clone())
                    .or_else(|| include_site(a, p.file_id));
                let Some(here) = here else { continue };
                let message = if p.message.is_empty() { d.message.clone() } else { p.message.clone() };
                if let Some(location) = location(a, enc, &Loc::new(p.file_id, p.range.clone())) {
                    related.push(lsp::DiagnosticRelatedInformation { location, message });
                }
                here
            }
        };
        for l in &d.labels {
            if Some(l) == primary {
                continue;
            }
            if let Some(location) = location(a, enc, &Loc::new(l.file_id, l.range.clone())) {
                let message = if l.message.is_empty() { "here".into() } else { l.message.clone() };
                related.push(lsp::DiagnosticRelatedInformation { location, message });
            }
        }
        let mut message = d.message.clone();
        if let Some(p) = primary.filter(|p| !p.message.is_empty()) {
            message.push_str(&format!(": {}", p.message));
        }
        for n in &d.notes {
            message.push_str(&format!("\nnote: {n}"));
        }
        let severity = match d.severity {
            Severity::Bug | Severity::Error => lsp::DiagnosticSeverity::ERROR,
            Severity::Warning => lsp::DiagnosticSeverity::WARNING,
            Severity::Note => lsp::DiagnosticSeverity::INFORMATION,
            Severity::Help => lsp::DiagnosticSeverity::HINT,
        };
        out.push(lsp::Diagnostic {
            range: lines.range(&span),
            severity: Some(severity),
            source: Some("tcasm".into()),
            message,
            related_information: (!related.is_empty()).then_some(related),
            ..Default::default()
        });
    }
    out
}

pub fn hover(a: &Analysis, enc: Encoding, at: lsp::Position) -> Option<lsp::Hover> {
    let lines = Lines::new(a.text(ROOT), enc);
    let (span, value) = a.hover(ROOT, lines.offset(at))?;
    Some(lsp::Hover {
        contents: lsp::HoverContents::Markup(lsp::MarkupContent { kind: lsp::MarkupKind::Markdown, value }),
        range: Some(lines.range(&span)),
    })
}

pub fn completion(
    a: &Analysis,
    enc: Encoding,
    at: lsp::Position,
    files: &[String],
) -> Option<lsp::CompletionResponse> {
    let lines = Lines::new(a.text(ROOT), enc);
    let offset = lines.offset(at);
    let text = a.text(ROOT);
    let line = &text[text[..offset].rfind('\n').map_or(0, |i| i + 1)..offset];
    let quoted = line.contains('"');
    let items = a
        .completions(ROOT, offset, files)
        .into_iter()
        .map(|c| {
            let kind = match c.kind {
                CompletionKind::TCode => lsp::CompletionItemKind::FUNCTION,
                CompletionKind::Directive => lsp::CompletionItemKind::KEYWORD,
                CompletionKind::Macro => lsp::CompletionItemKind::SNIPPET,
                CompletionKind::Register => lsp::CompletionItemKind::VARIABLE,
                CompletionKind::Param => lsp::CompletionItemKind::PROPERTY,
                CompletionKind::Const => lsp::CompletionItemKind::CONSTANT,
                CompletionKind::File => lsp::CompletionItemKind::FILE,
            };
            let insert_text = (c.kind == CompletionKind::File && !quoted).then(|| format!("\"{}\"", c.label));
            lsp::CompletionItem {
                label: c.label,
                kind: Some(kind),
                detail: Some(c.detail),
                insert_text,
                ..Default::default()
            }
        })
        .collect();
    Some(lsp::CompletionResponse::Array(items))
}

pub fn definition(
    a: &Analysis,
    enc: Encoding,
    url: &Url,
    at: lsp::Position,
) -> Option<lsp::GotoDefinitionResponse> {
    let lines = Lines::new(a.text(ROOT), enc);
    let loc = a.definition(ROOT, lines.offset(at))?;
    let mut l = location(a, enc, &loc)?;
    if loc.file == ROOT {
        l.uri = url.clone();
    }
    Some(lsp::GotoDefinitionResponse::Scalar(l))
}

pub fn references(
    a: &Analysis,
    enc: Encoding,
    url: &Url,
    at: lsp::Position,
    decl: bool,
) -> Option<Vec<lsp::Location>> {
    let lines = Lines::new(a.text(ROOT), enc);
    let refs = a.references(ROOT, lines.offset(at), decl);
    Some(
        refs.iter()
            .filter_map(|loc| {
                let mut l = location(a, enc, loc)?;
                if loc.file == ROOT {
                    l.uri = url.clone();
                }
                Some(l)
            })
            .collect(),
    )
}

#[allow(deprecated)] // `DocumentSymbol::deprecated`, which the type still requires.
fn outline_symbol(lines: &Lines<'_>, o: ide::Outline) -> lsp::DocumentSymbol {
    let kind = match o.kind {
        Kind::Macro => lsp::SymbolKind::FUNCTION,
        Kind::Param => lsp::SymbolKind::PROPERTY,
        Kind::Const => lsp::SymbolKind::CONSTANT,
        Kind::Scratch | Kind::Local => lsp::SymbolKind::VARIABLE,
        Kind::MacroParam | Kind::MacroLit => lsp::SymbolKind::TYPE_PARAMETER,
        Kind::File => lsp::SymbolKind::FILE,
    };
    let range = lines.range(&o.extent);
    let mut selection_range = lines.range(&o.name_span);
    if selection_range.start < range.start || selection_range.end > range.end {
        selection_range = range;
    }
    lsp::DocumentSymbol {
        name: if o.name.is_empty() { "?".into() } else { o.name },
        detail: Some(o.detail),
        kind,
        tags: None,
        deprecated: None,
        range,
        selection_range,
        children: Some(o.children.into_iter().map(|c| outline_symbol(lines, c)).collect()),
    }
}

pub fn symbols(a: &Analysis, enc: Encoding) -> Option<lsp::DocumentSymbolResponse> {
    let lines = Lines::new(a.text(ROOT), enc);
    let list = a.outline(ROOT).into_iter().map(|o| outline_symbol(&lines, o)).collect();
    Some(lsp::DocumentSymbolResponse::Nested(list))
}

pub fn semantic_tokens(a: &Analysis, enc: Encoding) -> Option<lsp::SemanticTokensResult> {
    let lines = Lines::new(a.text(ROOT), enc);
    let mut data = Vec::new();
    let (mut line, mut start) = (0u32, 0u32);
    for (span, h) in a.highlights(ROOT) {
        let (from, to) = (lines.position(span.start), lines.position(span.end));
        if from.line != to.line || to.character <= from.character {
            continue;
        }
        let (token_type, modifiers) = token_type(h);
        let delta_line = from.line - line;
        let delta_start = if delta_line == 0 { from.character - start } else { from.character };
        data.push(lsp::SemanticToken {
            delta_line,
            delta_start,
            length: to.character - from.character,
            token_type,
            token_modifiers_bitset: modifiers,
        });
        (line, start) = (from.line, from.character);
    }
    Some(lsp::SemanticTokensResult::Tokens(lsp::SemanticTokens { result_id: None, data }))
}

/// The edits that lay a document out canonically: one per changed line (formatting keeps
/// every line and its ending, but for a newline it adds at the end).
pub fn formatting(text: &str, enc: Encoding) -> Vec<lsp::TextEdit> {
    let formatted = ide::format::format(text);
    let lines = Lines::new(text, enc);
    let old: Vec<&str> = text.split_inclusive('\n').collect();
    let new: Vec<&str> = formatted.split_inclusive('\n').collect();
    if old.len() != new.len() {
        let all = lines.range(&(0..text.len()));
        return vec![lsp::TextEdit { range: all, new_text: formatted }];
    }
    let mut edits = Vec::new();
    let mut start = 0;
    for (o, n) in old.iter().zip(&new) {
        if o != n {
            let range = lines.range(&(start..start + o.len()));
            edits.push(lsp::TextEdit { range, new_text: n.to_string() });
        }
        start += o.len();
    }
    edits
}

pub fn code_actions(
    a: &Analysis,
    enc: Encoding,
    p: &lsp::CodeActionParams,
) -> Option<lsp::CodeActionResponse> {
    let lines = Lines::new(a.text(ROOT), enc);
    let url = &p.text_document.uri;
    let mut out = Vec::new();
    let mut seen = std::collections::HashSet::new();
    let mut offer = |span: std::ops::Range<usize>, diagnostic: Option<&lsp::Diagnostic>| {
        for fix in a.fixes(ROOT, span) {
            if !seen.insert((fix.loc.span.clone(), fix.replacement.clone())) {
                continue;
            }
            let edit = lsp::TextEdit { range: lines.range(&fix.loc.span), new_text: fix.replacement };
            out.push(lsp::CodeActionOrCommand::CodeAction(lsp::CodeAction {
                title: fix.title,
                kind: Some(lsp::CodeActionKind::QUICKFIX),
                diagnostics: diagnostic.map(|d| vec![d.clone()]),
                edit: Some(lsp::WorkspaceEdit {
                    changes: Some([(url.clone(), vec![edit])].into_iter().collect()),
                    ..Default::default()
                }),
                is_preferred: Some(true),
                ..Default::default()
            }));
        }
    };
    for d in &p.context.diagnostics {
        offer(lines.offset(d.range.start)..lines.offset(d.range.end), Some(d));
    }
    offer(lines.offset(p.range.start)..lines.offset(p.range.end), None);
    Some(out)
}

pub fn inlay_hints(
    a: &Analysis,
    enc: Encoding,
    range: lsp::Range,
    cycles: &[(tcir::debug::SourceSpan, u64)],
) -> Vec<lsp::InlayHint> {
    let lines = Lines::new(a.text(ROOT), enc);
    a.hints(ROOT, cycles)
        .into_iter()
        .map(|h| (lines.position(h.at), h.text))
        .filter(|(p, _)| range.start.line <= p.line && p.line <= range.end.line)
        .map(|(position, text)| lsp::InlayHint {
            position,
            label: lsp::InlayHintLabel::String(text),
            kind: None,
            text_edits: None,
            tooltip: None,
            padding_left: Some(true),
            padding_right: None,
            data: None,
        })
        .collect()
}

/// Every place in the file that names what the word at `at` names.
pub fn document_highlights(
    a: &Analysis,
    enc: Encoding,
    at: lsp::Position,
) -> Option<Vec<lsp::DocumentHighlight>> {
    let lines = Lines::new(a.text(ROOT), enc);
    let places = a.references(ROOT, lines.offset(at), true);
    Some(
        places
            .into_iter()
            .filter(|l| l.file == ROOT)
            .map(|l| lsp::DocumentHighlight { range: lines.range(&l.span), kind: None })
            .collect(),
    )
}

pub fn prepare_rename(
    a: &Analysis,
    enc: Encoding,
    at: lsp::Position,
) -> Result<Option<lsp::PrepareRenameResponse>, String> {
    let lines = Lines::new(a.text(ROOT), enc);
    let (_, span) = a.renamable(ROOT, lines.offset(at))?;
    Ok(Some(lsp::PrepareRenameResponse::Range(lines.range(&span))))
}

pub fn rename(
    a: &Analysis,
    enc: Encoding,
    url: &Url,
    at: lsp::Position,
    to: &str,
) -> Result<Option<lsp::WorkspaceEdit>, String> {
    let lines = Lines::new(a.text(ROOT), enc);
    let places = a.rename(ROOT, lines.offset(at), to)?;
    let edits = places
        .iter()
        .map(|l| lsp::TextEdit { range: lines.range(&l.span), new_text: to.to_string() })
        .collect();
    Ok(Some(lsp::WorkspaceEdit {
        changes: Some([(url.clone(), edits)].into_iter().collect()),
        ..Default::default()
    }))
}
