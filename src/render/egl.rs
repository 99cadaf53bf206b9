//! A headless OpenGL context through EGL, for MuJoCo's offscreen renderer:
//! a GPU's driver where one is present, else Mesa's software rasteriser
//! (llvmpipe). libEGL is loaded at run time, so a machine without it runs
//! everything but `render`, which stops with the packages to install.

use khronos_egl as egl;

use crate::Error;

/// What to install where no EGL context can be made (Debian's names).
pub const PACKAGES: &str = "libegl1 libegl-mesa0 libgl1-mesa-dri (Debian: `sudo apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri`, or `make render-deps`)";

/// Names the libEGL to load instead of the system's `libEGL.so.1` (a
/// driver's own, say).
pub const LIBRARY_VAR: &str = "MBRL_EGL_LIBRARY";

/// `EGL_PLATFORM_SURFACELESS_MESA`: a display with no window system.
const PLATFORM_SURFACELESS: egl::Enum = 0x31DD;

/// An EGL display, context and pbuffer, current on the thread that made it.
pub struct GlContext {
    lib: egl::DynamicInstance<egl::EGL1_5>,
    display: egl::Display,
    context: egl::Context,
    surface: Option<egl::Surface>,
}

fn no_context(what: &str) -> Error {
    Error::Render(format!("no offscreen OpenGL context: {what} (fix: install {PACKAGES})"))
}

impl GlContext {
    /// Makes a context with a `width` × `height` pbuffer (or none, where the
    /// display renders without surfaces) and makes it current.
    pub fn new(width: i32, height: i32) -> Result<Self, Error> {
        // SAFETY: loads a libEGL, whose entry points match the EGL 1.5 API it declares.
        let lib = match std::env::var_os(LIBRARY_VAR) {
            Some(path) => unsafe { egl::DynamicInstance::<egl::EGL1_5>::load_required_from_filename(&path) }
                .map_err(|e| no_context(&format!("{LIBRARY_VAR}={}: {e}", path.to_string_lossy())))?,
            None => unsafe { egl::DynamicInstance::<egl::EGL1_5>::load_required() }.map_err(|e| no_context(&format!("libEGL.so.1 could not be loaded ({e})")))?,
        };
        let display = Self::display(&lib)?;
        lib.bind_api(egl::OPENGL_API).map_err(|e| no_context(&format!("EGL has no desktop OpenGL ({e})")))?;
        let attributes = [egl::SURFACE_TYPE, egl::PBUFFER_BIT, egl::RENDERABLE_TYPE, egl::OPENGL_BIT, egl::RED_SIZE, 8, egl::GREEN_SIZE, 8, egl::BLUE_SIZE, 8, egl::DEPTH_SIZE, 24, egl::NONE];
        let config = lib
            .choose_first_config(display, &attributes)
            .map_err(|e| no_context(&format!("eglChooseConfig: {e}")))?
            .ok_or_else(|| no_context("no EGL configuration renders desktop OpenGL to a pbuffer"))?;
        let context = match lib.create_context(display, config, None, &[egl::NONE]) {
            Ok(c) => c,
            Err(e) => {
                let _ = lib.terminate(display);
                return Err(no_context(&format!("eglCreateContext: {e}")));
            }
        };
        let surface = lib.create_pbuffer_surface(display, config, &[egl::WIDTH, width, egl::HEIGHT, height, egl::NONE]).ok();
        // Owned from here: a failure below releases it on drop.
        let gl = GlContext { lib, display, context, surface };
        gl.make_current().map_err(|e| no_context(&e.to_string()))?;
        Ok(gl)
    }

    /// The surfaceless platform (Mesa, no window system), else the default display.
    fn display(lib: &egl::DynamicInstance<egl::EGL1_5>) -> Result<egl::Display, Error> {
        // SAFETY: EGL_DEFAULT_DISPLAY is a valid native display for either call.
        let candidates = [
            unsafe { lib.get_platform_display(PLATFORM_SURFACELESS, egl::DEFAULT_DISPLAY, &[egl::ATTRIB_NONE]) }.ok(),
            unsafe { lib.get_display(egl::DEFAULT_DISPLAY) },
        ];
        let mut last = String::from("no EGL display");
        for display in candidates.into_iter().flatten() {
            match lib.initialize(display) {
                Ok(_) => return Ok(display),
                Err(e) => last = format!("eglInitialize: {e}"),
            }
        }
        Err(no_context(&last))
    }
}

impl GlContext {
    /// Makes this context current again (another camera's may be).
    pub fn make_current(&self) -> Result<(), Error> {
        self.lib.make_current(self.display, self.surface, self.surface, Some(self.context)).map_err(|e| Error::Render(format!("eglMakeCurrent: {e}")))
    }
}

impl Drop for GlContext {
    fn drop(&mut self) {
        let _ = self.lib.make_current(self.display, None, None, None);
        if let Some(s) = self.surface {
            let _ = self.lib.destroy_surface(self.display, s);
        }
        let _ = self.lib.destroy_context(self.display, self.context);
        let _ = self.lib.terminate(self.display);
    }
}
