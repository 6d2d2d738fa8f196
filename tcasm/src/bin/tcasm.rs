//! The `tcasm` command line: argument parsing, then the driver's module for each
//! subcommand.

use clap::{Parser, Subcommand};
use std::process::ExitCode;
use tcasm::diag::{Color, MessageFormat, Output};
use tcasm::driver::{self, Error};

/// The T-code toolchain: assemble, inspect and render procedural textures.
#[derive(Parser, Debug)]
#[command(name = "tcasm", version, about, long_about = None)]
#[command(after_help = "Example:\n  tcasm render stdlib/checker.tc -o checker.png --size 256 --uv-scale 4")]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// When to colour diagnostics: `auto` colours them on a terminal unless `NO_COLOR` is
    /// set.
    #[arg(long, global = true, value_enum, default_value_t = Color::Auto, value_name = "WHEN")]
    color: Color,
    /// How to write diagnostics: `human`, or `json` (one object a line on standard error:
    /// file, line, column, severity, message, labels, notes).
    #[arg(long, global = true, value_enum, default_value_t = MessageFormat::Human, value_name = "FORMAT")]
    message_format: MessageFormat,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Check a file and report every error in it (exit code 1 on errors).
    Check {
        #[command(flatten)]
        source: driver::Source,
    },
    /// Print a file's IR in its text form.
    Ir(driver::ir::Args),
    /// Render a texture on a flat, screen-aligned surface to a PNG.
    Render(driver::render::Args),
    /// Render every stdlib texture into DIR/gallery/ and write DIR/gallery.md.
    Gallery(driver::gallery::Args),
    /// Measure throughput on texture files, side by side: the interpreter, the native
    /// backend on one core and on all, hand-written Rust where it exists, and the WGSL
    /// backend where an adapter is found (medians).
    #[cfg(feature = "native")]
    Bench(driver::bench::Args),
    /// Print the x86-64 code the native backend generates for a file (Cranelift's
    /// listing): the kernel's loop, in groups of four pixels per iteration.
    #[cfg(feature = "native")]
    Asm(driver::asm::Args),
    /// Print the WGSL compute shader the WGSL backend generates for a file, validated by
    /// naga (docs/wgsl.md: its bindings, and how to run it from another program).
    #[cfg(feature = "wgsl")]
    Wgsl(driver::wgsl::Args),
    /// Print the IGC command listing the Pixel-Planes 5 backend generates for a file, each
    /// group of commands under the source line it came from; `--stats` for its costs.
    #[cfg(feature = "pp5")]
    Igc(driver::igc::Args),
    /// Run a texture on two engines and report the first instruction where they part: its
    /// source line, the pixel and its inputs, and both values (exit code 1 where they do).
    Diverge(driver::diverge::Args),
    /// Run random programs on engines against the interpreter; each mismatch is shrunk to
    /// a few instructions and printed as IR text (exit code 1 where any differs).
    Difftest(driver::difftest::Args),
    /// List the built-in T-codes.
    Ops,
    /// Run the language server on standard input and output, for editors
    /// (docs/editors.md): diagnostics, hovers, completion, definitions, references,
    /// rename, symbols, highlighting, formatting, quick fixes and inlay hints.
    Lsp(driver::lsp::Args),
    /// Edit a texture live in a browser (docs/editor.md): the picture follows the text as
    /// it is typed and the literal under the pointer as it is dragged; each line's
    /// Pixel-Planes costs and every diagnostic in place.
    #[cfg(feature = "edit")]
    Edit(driver::edit::Args),
}

fn run(command: Command) -> driver::Result<()> {
    match command {
        Command::Check { source } => driver::check(&source),
        Command::Ir(args) => driver::ir::run(&args),
        Command::Render(args) => driver::render::run(&args),
        Command::Gallery(args) => driver::gallery::run(&args),
        #[cfg(feature = "native")]
        Command::Bench(args) => driver::bench::run(&args),
        #[cfg(feature = "native")]
        Command::Asm(args) => driver::asm::run(&args),
        #[cfg(feature = "wgsl")]
        Command::Wgsl(args) => driver::wgsl::run(&args),
        #[cfg(feature = "pp5")]
        Command::Igc(args) => driver::igc::run(&args),
        Command::Ops => driver::ops(),
        Command::Lsp(args) => driver::lsp::run(&args),
        #[cfg(feature = "edit")]
        Command::Edit(args) => driver::edit::run(&args),
        Command::Difftest(args) => {
            if driver::difftest::run(&args)? {
                Ok(())
            } else {
                Err(Error::Diverged)
            }
        }
        Command::Diverge(args) => {
            if driver::diverge::run(&args)? {
                Ok(())
            } else {
                Err(Error::Diverged)
            }
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    tcasm::diag::set_output(Output { color: cli.color, format: cli.message_format });
    match run(cli.command) {
        Ok(()) | Err(Error::ClosedPipe) => ExitCode::SUCCESS,
        // Its diagnostics are on standard error already.
        Err(Error::Diagnosed | Error::Diverged) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
