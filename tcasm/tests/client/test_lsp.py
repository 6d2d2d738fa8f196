"""`tcasm lsp` driven by pytest-lsp, a language client that is not ours.

Run from the repository root after building: `python3 -m pytest tcasm/tests/client`
(`TCASM` names the binary; `target/debug/tcasm` by default).
"""

import asyncio
import os
import pathlib

import pytest_lsp
from lsprotocol import types
from pytest_lsp import ClientServerConfig, LanguageClient

ROOT = pathlib.Path(__file__).resolve().parents[3]
STDLIB = ROOT / "stdlib"
TCASM = os.environ.get("TCASM", str(ROOT / "target" / "debug" / "tcasm"))


@pytest_lsp.fixture(config=ClientServerConfig(server_command=[TCASM, "lsp"]))
async def client(lsp_client: LanguageClient):
    result = await lsp_client.initialize_session(
        types.InitializeParams(capabilities=types.ClientCapabilities())
    )
    caps = result.capabilities
    assert caps.hover_provider and caps.definition_provider and caps.references_provider
    assert caps.semantic_tokens_provider.legend.token_types[0] == "function"
    yield
    await lsp_client.shutdown_session()


def uri_of(path: pathlib.Path) -> str:
    return path.resolve().as_uri()


def open_doc(client: LanguageClient, uri: str, text: str, version: int = 1):
    client.text_document_did_open(
        types.DidOpenTextDocumentParams(
            text_document=types.TextDocumentItem(
                uri=uri, language_id="tcode", version=version, text=text
            )
        )
    )


async def diagnostics(client: LanguageClient, uri: str):
    """The diagnostics published for `uri` once every change before now is analysed."""
    await client.text_document_document_symbol_async(
        types.DocumentSymbolParams(text_document=types.TextDocumentIdentifier(uri=uri))
    )
    for _ in range(100):
        if uri in client.diagnostics:
            return client.diagnostics[uri]
        await asyncio.sleep(0.01)
    raise AssertionError(f"no diagnostics for {uri}")


def position_of(text: str, needle: str, offset: int = 0) -> types.Position:
    i = text.index(needle) + offset
    line = text[:i].count("\n")
    return types.Position(line=line, character=i - (text.rfind("\n", 0, i) + 1))


def brick(client: LanguageClient):
    path = STDLIB / "brick.tc"
    text = path.read_text()
    uri = uri_of(path)
    open_doc(client, uri, text)
    return uri, text


async def test_diagnostics_on_open_and_after_a_fix(client: LanguageClient, tmp_path):
    uri = uri_of(tmp_path / "typo.tc")
    open_doc(client, uri, "set A; 1\ncopy D_Red, B\n")
    found = await diagnostics(client, uri)
    assert len(found) == 1
    assert "undefined register `B`" in found[0].message
    assert found[0].severity == types.DiagnosticSeverity.Error
    assert found[0].range.start == types.Position(line=1, character=12)

    client.diagnostics.pop(uri)
    client.text_document_did_change(
        types.DidChangeTextDocumentParams(
            text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=2),
            content_changes=[
                types.TextDocumentContentChangePartial(
                    range=types.Range(
                        start=types.Position(line=1, character=12),
                        end=types.Position(line=1, character=13),
                    ),
                    text="A",
                )
            ],
        )
    )
    assert list(await diagnostics(client, uri)) == []


async def test_hover(client: LanguageClient):
    uri, text = brick(client)
    doc = types.TextDocumentIdentifier(uri=uri)
    hover = await client.text_document_hover_async(
        types.HoverParams(text_document=doc, position=position_of(text, "swave MX", 1))
    )
    assert "swave DEST, X, WIDTH; PHASE, FREQ, DUTY" in hover.contents.value
    hover = await client.text_document_hover_async(
        types.HoverParams(text_document=doc, position=position_of(text, "mul WX, D", 8))
    )
    assert "texture scale factor" in hover.contents.value


async def test_completion(client: LanguageClient):
    uri, text = brick(client)
    doc = types.TextDocumentIdentifier(uri=uri)
    at_start = position_of(text, "floor R, Y")
    items = await client.text_document_completion_async(
        types.CompletionParams(text_document=doc, position=at_start)
    )
    labels = {i.label for i in items}
    assert {"swave", "fnoise", "cxor", "include"} <= labels
    after_semi = position_of(text, "; courses\n", 2)
    items = await client.text_document_completion_async(
        types.CompletionParams(text_document=doc, position=after_semi)
    )
    assert "bricks" in {i.label for i in items}


async def test_definition_and_references(client: LanguageClient):
    uri, text = brick(client)
    doc = types.TextDocumentIdentifier(uri=uri)
    use = position_of(text, "; bricks\n", 3)
    found = await client.text_document_definition_async(
        types.DefinitionParams(text_document=doc, position=use)
    )
    assert found.uri == uri
    assert found.range.start == position_of(text, "bricks =")
    refs = await client.text_document_references_async(
        types.ReferenceParams(
            text_document=doc,
            position=use,
            context=types.ReferenceContext(include_declaration=True),
        )
    )
    assert len(refs) == 3
    include = position_of(text, '"macros.tc"', 2)
    target = await client.text_document_definition_async(
        types.DefinitionParams(text_document=doc, position=include)
    )
    assert target.uri.endswith("/stdlib/macros.tc")


async def test_symbols_and_semantic_tokens(client: LanguageClient):
    path = STDLIB / "macros.tc"
    uri = uri_of(path)
    open_doc(client, uri, path.read_text())
    doc = types.TextDocumentIdentifier(uri=uri)
    symbols = await client.text_document_document_symbol_async(
        types.DocumentSymbolParams(text_document=doc)
    )
    by_name = {s.name: s for s in symbols}
    assert by_name["cxor"].kind == types.SymbolKind.Function
    assert [c.name for c in by_name["cxor"].children] == ["dst", "a", "b", "t"]
    tokens = await client.text_document_semantic_tokens_full_async(
        types.SemanticTokensParams(text_document=doc)
    )
    assert len(tokens.data) % 5 == 0 and len(tokens.data) > 100


async def test_formatting_and_quick_fix(client: LanguageClient, tmp_path):
    uri = uri_of(tmp_path / "fix.tc")
    text = "set  R;0.5\ncopy D_Red,R\ncopy D_Green, R\ncopy D_Blue, d_blue\n"
    open_doc(client, uri, text)
    doc = types.TextDocumentIdentifier(uri=uri)
    edits = await client.text_document_formatting_async(
        types.DocumentFormattingParams(
            text_document=doc, options=types.FormattingOptions(tab_size=4, insert_spaces=True)
        )
    )
    assert [e.new_text for e in edits] == ["set R; 0.5\n", "copy D_Red, R\n"]

    found = await diagnostics(client, uri)
    error = next(d for d in found if "d_blue" in d.message)
    actions = await client.text_document_code_action_async(
        types.CodeActionParams(
            text_document=doc,
            range=error.range,
            context=types.CodeActionContext(diagnostics=[error]),
        )
    )
    fix = actions[0]
    assert fix.kind == types.CodeActionKind.QuickFix
    assert fix.edit.changes[uri][0].new_text == "D_Blue"


async def test_inlay_hints(client: LanguageClient):
    uri, text = brick(client)
    hints = await client.text_document_inlay_hint_async(
        types.InlayHintParams(
            text_document=types.TextDocumentIdentifier(uri=uri),
            range=types.Range(
                start=types.Position(line=0, character=0),
                end=types.Position(line=100, character=0),
            ),
        )
    )
    line = position_of(text, "swave MX").line
    hint = next(h for h in hints if h.position.line == line)
    assert hint.label.startswith("17 bits")


async def test_rename(client: LanguageClient, tmp_path):
    uri = uri_of(tmp_path / "rename.tc")
    text = "mul A, U; 2\ncopy D_Red, A\ncopy D_Green, A\n"
    open_doc(client, uri, text)
    edit = await client.text_document_rename_async(
        types.RenameParams(
            text_document=types.TextDocumentIdentifier(uri=uri),
            position=types.Position(line=0, character=4),
            new_name="Level",
        )
    )
    assert sorted(e.range.start.line for e in edit.changes[uri]) == [0, 1, 2]
    assert {e.new_text for e in edit.changes[uri]} == {"Level"}
