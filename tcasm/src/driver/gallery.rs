//! `tcasm gallery`: every stdlib texture and scene rendered into a folder, with a Markdown
//! page.

use super::{load, read, stdlib_textures, Error, Result};
use crate::render::{shade, Sampling};
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The folder to write into (the repository's `docs` for its gallery).
    pub dir: PathBuf,
    /// Pixels on a side of each picture.
    #[arg(long, default_value = "128")]
    pub size: u32,
}

/// A texture's description: its opening comment, up to its first blank line.
fn about(text: &str) -> String {
    let lines: Vec<&str> = text
        .lines()
        .take_while(|l| l.starts_with('#') && !l.starts_with("# view:"))
        .map(|l| l.trim_start_matches('#').trim())
        .collect();
    lines.join(" ").replace('|', "\\|")
}

pub fn run(args: &Args) -> Result<()> {
    let pictures = args.dir.join("gallery");
    std::fs::create_dir_all(&pictures)
        .map_err(|e| Error::Write { path: pictures.clone(), message: e.to_string() })?;
    let mut md = String::from(
        "# Gallery\n\nEvery stdlib texture, then every stdlib scene. Each texture rendered by the reference interpreter on a flat surface at the\n\
         scale and time its `# view:` line asks for. Regenerate with\n\n\
         ```\ncargo run --release -p tcasm -- gallery docs\n```\n\n| texture | | what it is |\n|---|---|---|\n",
    );
    for f in stdlib_textures() {
        let name = f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let text = read(&f)?;
        let loaded = load(&f, &[])?;
        let (program, surface) = (&loaded.program, loaded.view.surface(args.size, args.size));
        let image = shade(program, &program.default_params(), &surface, Sampling::Filtered)?;
        image.write_png(&pictures.join(format!("{name}.png")))?;
        md.push_str(&format!("| `{name}.tc` | ![{name}](gallery/{name}.png) | {} |\n", about(&text)));
        eprintln!("rendered {name}");
    }
    md.push_str(
        "\n## Scenes\n\nEvery stdlib scene (`stdlib/scenes/`), its first frame, 320 pixels wide, on the reference\n\
         interpreter and rasterizer: `tcasm render stdlib/scenes/NAME.toml -o NAME.png` draws it at its own\n\
         size, `--frames N` animates it.\n\n| scene | | what it is |\n|---|---|---|\n",
    );
    for f in super::stdlib_scenes() {
        let name = f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let text = read(&f)?;
        let scene = super::scene::load(&f, &[])?;
        let built = super::scene::build(super::engines::Kind::Interp, &scene)?;
        let engines: Vec<&dyn tcir::engine::Engine> = built.iter().map(|e| e.as_ref()).collect();
        let [w, h] = scene.camera.size;
        let shot = crate::scene::Shot { size: [320, 320 * h / w.max(1)], ..scene.shot(0) };
        let frame = crate::scene::render(&scene, &engines, &shot, crate::scene::Rasterizer::Reference)?;
        frame.image().write_png(&pictures.join(format!("scene-{name}.png")))?;
        md.push_str(&format!("| `{name}.toml` | ![{name}](gallery/scene-{name}.png) | {} |\n", about(&text)));
        eprintln!("rendered the scene {name}");
    }
    let path = args.dir.join("gallery.md");
    write(&path, &md)?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|e| Error::Write { path: path.to_path_buf(), message: e.to_string() })
}
