//! Writing frames out: MP4 through ffmpeg where it is on the PATH, else an
//! animated GIF; and the checks a clip must pass (frames not blank, and
//! changing over the clip).

use std::io::Write as _;
use std::path::Path;
use std::process::{Command, Stdio};

use super::camera::Frame;
use crate::Error;

/// A clip's container, from its file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Mp4,
    Gif,
}

impl Format {
    pub fn of(path: &Path) -> Result<Self, Error> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("mp4") => Ok(Format::Mp4),
            Some("gif") => Ok(Format::Gif),
            _ => Err(Error::Render(format!("{}: write a .mp4 (with ffmpeg) or a .gif", path.display()))),
        }
    }

    /// MP4 where ffmpeg runs, else GIF.
    pub fn available() -> Self {
        if ffmpeg_runs() {
            Format::Mp4
        } else {
            Format::Gif
        }
    }

    pub fn extension(self) -> &'static str {
        match self {
            Format::Mp4 => "mp4",
            Format::Gif => "gif",
        }
    }
}

fn ffmpeg_runs() -> bool {
    Command::new("ffmpeg").arg("-version").stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok_and(|s| s.success())
}

/// Writes `frames` at `fps` to `path` (its extension picks the format).
pub fn write(frames: &[Frame], fps: u32, path: &Path) -> Result<(), Error> {
    let first = frames.first().ok_or_else(|| Error::Render("no frames to write".into()))?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::Render(format!("{}: {e}", dir.display())))?;
    }
    let tmp = path.with_extension(format!("part.{}", path.extension().and_then(|e| e.to_str()).unwrap_or("clip")));
    match Format::of(path)? {
        Format::Mp4 => mp4(frames, fps, first, &tmp)?,
        Format::Gif => gif(frames, fps, first, &tmp)?,
    }
    std::fs::rename(&tmp, path).map_err(|e| Error::Render(format!("{}: {e}", path.display())))
}

fn mp4(frames: &[Frame], fps: u32, first: &Frame, path: &Path) -> Result<(), Error> {
    if first.width % 2 == 1 || first.height % 2 == 1 {
        return Err(Error::Render(format!("{}: H.264 in MP4 needs an even width and height, got {} × {} (fix: even --width and --height, or a .gif)", path.display(), first.width, first.height)));
    }
    let size = format!("{}x{}", first.width, first.height);
    let mut child = Command::new("ffmpeg")
        .args(["-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", &size, "-r", &fps.to_string(), "-i", "-"])
        .args(["-c:v", "libx264", "-pix_fmt", "yuv420p", "-movflags", "+faststart", "-f", "mp4"])
        .arg(path)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| Error::Render(format!("running ffmpeg: {e} (fix: install ffmpeg, or write a .gif)")))?;
    let mut stdin = child.stdin.take().expect("piped");
    // An ffmpeg that stopped early closes the pipe: its own message says why.
    let written = frames.iter().try_for_each(|f| stdin.write_all(&f.rgb));
    drop(stdin);
    let out = child.wait_with_output().map_err(|e| Error::Render(format!("ffmpeg: {e}")))?;
    if !out.status.success() || written.is_err() {
        let why = String::from_utf8_lossy(&out.stderr).trim().to_string();
        return Err(Error::Render(format!("ffmpeg: {}", if why.is_empty() { written.err().map_or("failed".into(), |e| e.to_string()) } else { why })));
    }
    Ok(())
}

fn gif(frames: &[Frame], fps: u32, first: &Frame, path: &Path) -> Result<(), Error> {
    let err = |e: gif::EncodingError| Error::Render(format!("{}: {e}", path.display()));
    let file = std::fs::File::create(path).map_err(|e| Error::Render(format!("{}: {e}", path.display())))?;
    let (w, h) = (first.width as u16, first.height as u16);
    let mut encoder = gif::Encoder::new(std::io::BufWriter::new(file), w, h, &[]).map_err(err)?;
    encoder.set_repeat(gif::Repeat::Infinite).map_err(err)?;
    let delay = (100 / fps.max(1)) as u16;
    for f in frames {
        // Speed 1 (NeuQuant sampling every pixel): at 10 the overlay's white
        // text quantised to pink. A few hundred frames take seconds either way.
        let mut frame = gif::Frame::from_rgb_speed(w, h, &f.rgb, 1);
        frame.delay = delay;
        encoder.write_frame(&frame).map_err(err)?;
    }
    // The trailer and the buffer's last bytes: a full disk is an error here, not a short file.
    let mut writer = encoder.into_inner().map_err(|e| Error::Render(format!("{}: {e}", path.display())))?;
    writer.flush().map_err(|e| Error::Render(format!("{}: {e}", path.display())))
}

/// The spread of a frame's brightness: near 0 for a blank (one-colour) frame.
pub fn brightness_spread(f: &Frame) -> f64 {
    let lum: Vec<f64> = f.rgb.chunks_exact(3).map(|p| 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64).collect();
    let mean = lum.iter().sum::<f64>() / lum.len().max(1) as f64;
    (lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / lum.len().max(1) as f64).sqrt()
}

/// The mean absolute difference of two frames' channels (0: identical).
pub fn difference(a: &Frame, b: &Frame) -> f64 {
    a.rgb.iter().zip(&b.rgb).map(|(x, y)| (*x as f64 - *y as f64).abs()).sum::<f64>() / a.rgb.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_one_colour_frame_is_blank_and_two_different_frames_differ() {
        let grey = Frame { width: 4, height: 2, rgb: vec![128; 24] };
        assert!(brightness_spread(&grey) < 1e-9);
        let mut half = grey.clone();
        half.rgb[..12].fill(0);
        assert!(brightness_spread(&half) > 60.0);
        assert!((difference(&grey, &half) - 64.0).abs() < 1e-9);
        assert_eq!(difference(&grey, &grey), 0.0);
        assert!(Format::of(Path::new("a.avi")).is_err());
        assert_eq!(Format::of(Path::new("a.gif")).unwrap(), Format::Gif);
    }
}
