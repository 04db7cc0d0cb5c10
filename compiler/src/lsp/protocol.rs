//! The answers to the protocol's requests, and diagnostics in the protocol's terms.

use std::collections::BTreeMap;

use compiler::check::{Analysis, CheckResult, ConstraintPlan};
use dsl::{FileId, Severity, Span};
use lsp_types as lsp;

use super::analysis::{self, CompletionKind, FileAnalysis, Symbol};
use super::text::{path_to_uri, LineIndex};
use super::tokens;
use super::Document;

pub fn initialize_result() -> lsp::InitializeResult {
    lsp::InitializeResult {
        capabilities: lsp::ServerCapabilities {
            text_document_sync: Some(lsp::TextDocumentSyncCapability::Kind(
                lsp::TextDocumentSyncKind::FULL,
            )),
            hover_provider: Some(lsp::HoverProviderCapability::Simple(true)),
            definition_provider: Some(lsp::OneOf::Left(true)),
            references_provider: Some(lsp::OneOf::Left(true)),
            document_symbol_provider: Some(lsp::OneOf::Left(true)),
            document_formatting_provider: Some(lsp::OneOf::Left(true)),
            completion_provider: Some(lsp::CompletionOptions {
                trigger_characters: Some(vec![".".to_string()]),
                ..Default::default()
            }),
            code_action_provider: Some(lsp::CodeActionProviderCapability::Options(
                lsp::CodeActionOptions {
                    code_action_kinds: Some(vec![lsp::CodeActionKind::QUICKFIX]),
                    ..Default::default()
                },
            )),
            semantic_tokens_provider: Some(
                lsp::SemanticTokensServerCapabilities::SemanticTokensOptions(
                    lsp::SemanticTokensOptions {
                        legend: tokens::legend(),
                        full: Some(lsp::SemanticTokensFullOptions::Bool(true)),
                        range: Some(false),
                        ..Default::default()
                    },
                ),
            ),
            ..Default::default()
        },
        server_info: Some(lsp::ServerInfo {
            name: "descent".to_string(),
            version: Some(env!("CARGO_PKG_VERSION").to_string()),
        }),
    }
}

fn doc<'d>(docs: &'d BTreeMap<String, Document>, uri: &lsp::Uri) -> Result<&'d Document, String> {
    docs.get(uri.as_str())
        .ok_or_else(|| format!("`{}` is not open", uri.as_str()))
}

/// The file of the check that is the document itself (the prelude for its read-only copy).
fn root_file(doc: &Document) -> FileId {
    if super::prelude::is_prelude(&doc.path) {
        return FileId(0);
    }
    doc.result
        .sources
        .files
        .iter()
        .enumerate()
        .skip(1)
        .find(|(_, f)| f.path == doc.path)
        .map_or(FileId(1), |(i, _)| FileId(i as u32))
}

/// The URI of a file of a check: the document's own for its root, `file:` for files on disk,
/// the read-only copy for the prelude ([`super::prelude`]).
fn file_uri(doc: &Document, file: FileId) -> Option<lsp::Uri> {
    if file == root_file(doc) {
        return Some(doc.uri.clone());
    }
    if file.0 == 0 {
        return path_to_uri(super::prelude::path()?);
    }
    path_to_uri(&doc.result.sources.files.get(file.0 as usize)?.path)
}

fn range_in(result: &CheckResult, span: Span) -> Option<lsp::Range> {
    let f = result.sources.files.get(span.file.0 as usize)?;
    Some(LineIndex::new(&f.text).range(span.range()))
}

/// Every diagnostic of a document's check by the URI of its file (the prelude's left out, and
/// all of them for the prelude's read-only copy: checked as a file of its own, each of its
/// items would redefine the prelude's).
pub fn diagnostics_by_file(doc: &Document) -> BTreeMap<String, Vec<lsp::Diagnostic>> {
    let mut out: BTreeMap<String, Vec<lsp::Diagnostic>> = BTreeMap::new();
    if root_file(doc).0 == 0 {
        return out;
    }
    for d in &doc.result.diagnostics {
        if d.primary.span.file.0 == 0 {
            continue;
        }
        let Some(uri) = file_uri(doc, d.primary.span.file) else {
            continue;
        };
        if let Some(diag) = convert(doc, d) {
            out.entry(uri.as_str().to_string()).or_default().push(diag);
        }
    }
    out
}

/// A diagnostic as LSP has it: the message with its notes and help under it, secondary labels
/// as related information.
fn convert(doc: &Document, d: &dsl::Diagnostic) -> Option<lsp::Diagnostic> {
    let range = range_in(&doc.result, d.primary.span)?;
    let mut message = d.message.clone();
    for note in &d.notes {
        message.push_str(&format!("\nnote: {note}"));
    }
    if let Some(help) = &d.help {
        message.push_str(&format!("\nhelp: {help}"));
    }
    let related: Vec<lsp::DiagnosticRelatedInformation> = d
        .secondary
        .iter()
        .filter_map(|l| {
            Some(lsp::DiagnosticRelatedInformation {
                location: lsp::Location {
                    uri: file_uri(doc, l.span.file)?,
                    range: range_in(&doc.result, l.span)?,
                },
                message: if l.message.is_empty() {
                    "related".to_string()
                } else {
                    l.message.clone()
                },
            })
        })
        .collect();
    Some(lsp::Diagnostic {
        range,
        severity: Some(match d.severity {
            Severity::Error => lsp::DiagnosticSeverity::ERROR,
            Severity::Warning => lsp::DiagnosticSeverity::WARNING,
        }),
        code: Some(lsp::NumberOrString::String(d.code.to_string())),
        source: Some("descent".to_string()),
        message,
        related_information: (!related.is_empty()).then_some(related),
        ..Default::default()
    })
}

/// The document and the byte offset of a position in it (`None`: past the end of the text).
fn at<'d>(
    docs: &'d BTreeMap<String, Document>,
    p: &lsp::TextDocumentPositionParams,
) -> Result<(&'d Document, Option<usize>), String> {
    let d = doc(docs, &p.text_document.uri)?;
    Ok((d, LineIndex::new(&d.text).offset(p.position)))
}

pub fn hover(
    docs: &BTreeMap<String, Document>,
    p: lsp::HoverParams,
) -> Result<Option<lsp::Hover>, String> {
    let (d, offset) = at(docs, &p.text_document_position_params)?;
    let Some(offset) = offset else {
        return Ok(None);
    };
    let root = root_file(d);
    let a = FileAnalysis::new(&d.result, root);
    let name = a.at(offset);
    let constraint = constraint_at(d, root, offset);
    let mut value = name.map(|r| a.hover(&r.target)).unwrap_or_default();
    if let Some((plan, analysis)) = constraint {
        if !value.is_empty() {
            value.push_str("\n\n---\n\n");
        }
        value.push_str(&constraint_hover(plan, analysis));
    }
    let Some(span) = name.map(|r| r.span).or(constraint.map(|(p, _)| p.span)) else {
        return Ok(None);
    };
    Ok(Some(lsp::Hover {
        contents: lsp::HoverContents::Markup(lsp::MarkupContent {
            kind: lsp::MarkupKind::Markdown,
            value,
        }),
        range: range_in(&d.result, span),
    }))
}

/// The innermost constraint of the document's missions around byte `offset`, with the
/// analysis of its mission (from the last check: `check::analyze`).
fn constraint_at(
    d: &Document,
    root: FileId,
    offset: usize,
) -> Option<(&ConstraintPlan, &Analysis)> {
    let offset = offset as u32;
    d.analyses
        .iter()
        .flat_map(|a| a.constraints.iter().map(move |c| (c, a)))
        .filter(|(c, _)| c.span.file == root && c.span.start <= offset && offset <= c.span.end)
        .min_by_key(|(c, _)| c.span.len())
}

/// A constraint's curvature, how it is convexified and by which method.
fn constraint_hover(plan: &ConstraintPlan, analysis: &Analysis) -> String {
    let curvature = match &plan.curvature {
        Ok(c) => format!("{} (a convex set in the physical variables)", c.word()),
        Err(why) => format!("nonconvex in the physical variables: {why}"),
    };
    let how = if analysis.choice.explicit {
        "as the file says".to_string()
    } else {
        format!("`convexify auto`: {}", analysis.choice.reason)
    };
    format!(
        "**constraint**: {curvature}\n\n**convexified**: {}\n\nsolved by {} ({how})",
        plan.convexified.words(),
        compiler::check::method_words(analysis.choice.method),
    )
}

pub fn definition(
    docs: &BTreeMap<String, Document>,
    p: lsp::GotoDefinitionParams,
) -> Result<Option<lsp::GotoDefinitionResponse>, String> {
    let (d, offset) = at(docs, &p.text_document_position_params)?;
    let Some(offset) = offset else {
        return Ok(None);
    };
    let a = FileAnalysis::new(&d.result, root_file(d));
    let Some(span) = a.at(offset).and_then(|r| a.definition(&r.target)) else {
        return Ok(None);
    };
    let (Some(uri), Some(range)) = (file_uri(d, span.file), range_in(&d.result, span)) else {
        return Ok(None); // the prelude's copy could not be written
    };
    Ok(Some(lsp::GotoDefinitionResponse::Scalar(lsp::Location {
        uri,
        range,
    })))
}

/// Every use of the name at the position, in the document and the files it imports, with
/// its definition when the client asks for it; uses inside the prelude are in its read-only
/// copy.
pub fn references(
    docs: &BTreeMap<String, Document>,
    p: lsp::ReferenceParams,
) -> Result<Option<Vec<lsp::Location>>, String> {
    let (d, offset) = at(docs, &p.text_document_position)?;
    let Some(offset) = offset else {
        return Ok(None);
    };
    let a = FileAnalysis::new(&d.result, root_file(d));
    let Some(r) = a.at(offset) else {
        return Ok(None);
    };
    let definition = a.definition(&r.target);
    let locations = a
        .references(&r.target)
        .into_iter()
        .filter(|s| p.context.include_declaration || Some(*s) != definition)
        .filter_map(|s| {
            Some(lsp::Location {
                uri: file_uri(d, s.file)?,
                range: range_in(&d.result, s)?,
            })
        })
        .collect();
    Ok(Some(locations))
}

pub fn completion(
    docs: &BTreeMap<String, Document>,
    p: lsp::CompletionParams,
) -> Result<Option<lsp::CompletionResponse>, String> {
    let (d, offset) = at(docs, &p.text_document_position)?;
    let Some(offset) = offset else {
        return Ok(None);
    };
    let a = FileAnalysis::new(&d.result, root_file(d));
    let items = a
        .completions(&d.text, offset)
        .into_iter()
        .map(|c| lsp::CompletionItem {
            label: c.label,
            kind: Some(match c.kind {
                CompletionKind::Field => lsp::CompletionItemKind::FIELD,
                CompletionKind::Variable => lsp::CompletionItemKind::VARIABLE,
                CompletionKind::Constant => lsp::CompletionItemKind::CONSTANT,
                CompletionKind::Function => lsp::CompletionItemKind::FUNCTION,
                CompletionKind::Class => lsp::CompletionItemKind::CLASS,
                CompletionKind::Struct => lsp::CompletionItemKind::STRUCT,
                CompletionKind::Unit => lsp::CompletionItemKind::UNIT,
                CompletionKind::Key => lsp::CompletionItemKind::PROPERTY,
            }),
            detail: c.detail,
            ..Default::default()
        })
        .collect();
    Ok(Some(lsp::CompletionResponse::Array(items)))
}

#[allow(deprecated)] // `DocumentSymbol::deprecated` must be written; `tags` replaces it
pub fn document_symbols(
    docs: &BTreeMap<String, Document>,
    p: lsp::DocumentSymbolParams,
) -> Result<Option<lsp::DocumentSymbolResponse>, String> {
    let d = doc(docs, &p.text_document.uri)?;
    let Some(ast) = d.result.index.asts.get(root_file(d).0 as usize) else {
        return Ok(None);
    };
    let ix = LineIndex::new(&d.text);
    fn convert(ix: &LineIndex, s: Symbol) -> lsp::DocumentSymbol {
        let kind = match s.detail.as_str() {
            "const" => lsp::SymbolKind::CONSTANT,
            "body" | "vehicle" | "table" => lsp::SymbolKind::STRUCT,
            "model" => lsp::SymbolKind::CLASS,
            "def" => lsp::SymbolKind::FUNCTION,
            "mission" | "simulation" | "campaign" | "sweep" => lsp::SymbolKind::MODULE,
            "field" => lsp::SymbolKind::FIELD,
            "param" | "input" => lsp::SymbolKind::PROPERTY,
            _ => lsp::SymbolKind::VARIABLE,
        };
        let children: Vec<lsp::DocumentSymbol> =
            s.children.into_iter().map(|c| convert(ix, c)).collect();
        lsp::DocumentSymbol {
            name: s.name,
            detail: Some(s.detail),
            kind,
            tags: None,
            deprecated: None,
            range: ix.range(s.span.range()),
            selection_range: ix.range(s.name_span.range()),
            children: (!children.is_empty()).then_some(children),
        }
    }
    let symbols = analysis::outline(ast)
        .into_iter()
        .map(|s| convert(&ix, s))
        .collect();
    Ok(Some(lsp::DocumentSymbolResponse::Nested(symbols)))
}

/// The semantic tokens of the document, from its last check (see [`tokens`]).
pub fn semantic_tokens(
    docs: &BTreeMap<String, Document>,
    p: lsp::SemanticTokensParams,
) -> Result<Option<lsp::SemanticTokensResult>, String> {
    let d = doc(docs, &p.text_document.uri)?;
    let a = FileAnalysis::new(&d.result, root_file(d));
    Ok(Some(lsp::SemanticTokensResult::Tokens(
        lsp::SemanticTokens {
            result_id: None,
            data: tokens::semantic_tokens(&d.text, &a),
        },
    )))
}

/// The `descent fmt` formatter: one edit replacing the text, none when it is formatted;
/// a file with syntax errors is not formatted (an error response says why).
pub fn formatting(
    docs: &BTreeMap<String, Document>,
    p: lsp::DocumentFormattingParams,
) -> Result<Option<Vec<lsp::TextEdit>>, String> {
    let d = doc(docs, &p.text_document.uri)?;
    let ast = dsl::parse(FileId(1), &d.text).map_err(|e| {
        format!(
            "not formatted: the file has a syntax error ({}: {})",
            e.code, e.message
        )
    })?;
    let formatted = dsl::format(&ast, &d.text);
    if formatted == d.text {
        return Ok(Some(Vec::new()));
    }
    Ok(Some(vec![lsp::TextEdit {
        range: LineIndex::new(&d.text).whole(),
        new_text: formatted,
    }]))
}

/// For every diagnostic in the range whose help is "did you mean `name`?": replace the name.
pub fn code_actions(
    docs: &BTreeMap<String, Document>,
    p: lsp::CodeActionParams,
) -> Result<Option<lsp::CodeActionResponse>, String> {
    let d = doc(docs, &p.text_document.uri)?;
    let root = root_file(d);
    let ix = LineIndex::new(&d.text);
    let (Some(lo), hi) = (ix.offset(p.range.start), ix.offset(p.range.end)) else {
        return Ok(None);
    };
    let hi = hi.unwrap_or(d.text.len());
    let mut actions = Vec::new();
    for diag in &d.result.diagnostics {
        let span = diag.primary.span;
        if span.file != root || span.end < lo as u32 || span.start > hi as u32 {
            continue;
        }
        let Some(name) = diag.help.as_deref().and_then(suggested_name) else {
            continue;
        };
        let written = d.text.get(span.range()).unwrap_or("");
        let is_name =
            !written.is_empty() && written.chars().all(|c| c.is_alphanumeric() || c == '_');
        if !is_name {
            continue;
        }
        let edit = lsp::TextEdit {
            range: ix.range(span.range()),
            new_text: name.to_string(),
        };
        #[allow(clippy::mutable_key_type)] // `Uri` is hashed by its text, which never changes
        let changes = std::collections::HashMap::from([(d.uri.clone(), vec![edit])]);
        actions.push(lsp::CodeActionOrCommand::CodeAction(lsp::CodeAction {
            title: format!("Replace `{written}` with `{name}`"),
            kind: Some(lsp::CodeActionKind::QUICKFIX),
            diagnostics: convert(d, diag).map(|x| vec![x]),
            edit: Some(lsp::WorkspaceEdit {
                changes: Some(changes),
                ..Default::default()
            }),
            is_preferred: Some(true),
            ..Default::default()
        }));
    }
    Ok(Some(actions))
}

/// `thrust_max` from "did you mean `thrust_max`?".
fn suggested_name(help: &str) -> Option<&str> {
    help.strip_prefix("did you mean `")?.strip_suffix("`?")
}
