//! The `tcasm` binary as its users run it: the command line (`cli`), the language server
//! over its protocol (`lsp`), and the live editor in a browser (`edit`). One test binary,
//! so that it is linked once.

mod cli;
#[cfg(feature = "edit")]
mod edit;
mod lsp;
