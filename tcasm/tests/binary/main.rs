//! The `tcasm` binary as its users run it: the command line (`cli`), and the language
//! server over its protocol (`lsp`). One test binary, so that it is linked once.

mod cli;
mod lsp;
