//! Sink operators: files, images, and the Foxglove viewer (live and recorded).

pub mod contrast;
pub mod figure;
pub mod fls_png;
pub mod foxglove;
pub mod georef;
pub mod landmark_files;
pub mod map_png;
pub mod ply;
pub mod waterfall;
pub mod waterfall_figure;

use sonarflow_runtime::{OpError, Registry};
use std::path::Path;

/// Creates the folder of an output file (if it has one).
pub fn create_parent(path: &Path) -> Result<(), OpError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| OpError::new(format!("cannot create `{}`: {e}", dir.display())))?;
    }
    Ok(())
}

/// Checks at the start of a run that `path` can be written (its folder made, the file created
/// or opened for writing, and a new one removed again), so that a bad output path is reported
/// before the survey rather than after it.
pub fn check_writable(path: &Path) -> Result<(), OpError> {
    create_parent(path)?;
    let existed = path.exists();
    std::fs::OpenOptions::new()
        .append(true)
        .create(true)
        .open(path)
        .map_err(|e| OpError::new(format!("cannot write `{}`: {e}", path.display())))?;
    if !existed {
        let _ = std::fs::remove_file(path);
    }
    Ok(())
}

/// Writes an output file, creating its folder, naming the file in any error.
pub fn write_file(path: &Path, contents: impl AsRef<[u8]>) -> Result<(), OpError> {
    create_parent(path)?;
    std::fs::write(path, contents)
        .map_err(|e| OpError::new(format!("cannot write `{}`: {e}", path.display())))
}

/// Writes a file that is only valid whole (GeoJSON, PNG) so a reader never sees half of it:
/// `write` fills `PATH.part`, which is then renamed over `path`.
pub fn replace_whole(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), OpError>,
) -> Result<(), OpError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".part");
    let tmp = std::path::PathBuf::from(tmp);
    write(&tmp)?;
    std::fs::rename(&tmp, path)
        .map_err(|e| OpError::new(format!("cannot write `{}`: {e}", path.display())))
}

/// Writes an image as PNG, creating its folder, whole (see [`replace_whole`]): a run killed
/// while it writes leaves the previous file or none, never a truncated one.
pub fn save_png(img: image::DynamicImage, path: &Path) -> Result<(), OpError> {
    create_parent(path)?;
    replace_whole(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|e| OpError::new(format!("cannot write `{}`: {e}", path.display())))
    })
}

pub fn register(reg: &mut Registry) {
    reg.register::<waterfall::WaterfallSink>()
        .register::<map_png::MapPng>()
        .register::<fls_png::FlsPng>()
        .register::<ply::PlySink>()
        .register::<landmark_files::GeoJsonSink>()
        .register::<landmark_files::CsvSink>();
    foxglove::register(reg);
}
