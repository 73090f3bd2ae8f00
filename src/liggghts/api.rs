//! LIGGGHTS' C library interface (`library.h` of LIGGGHTS 3.8.0, inherited from LAMMPS), loaded
//! at run time with `libloading` so that poretrap builds and runs without LIGGGHTS installed.
//!
//! Only the worker process (`poretrap liggghts-worker`) calls this: LIGGGHTS may call `exit()`
//! on an input error, which must not take poretrap down (see `worker.rs`).
//!
//! Functions used (all `extern "C"`, handle `void*`):
//! `lammps_open_no_mpi(int argc, char **argv, void **ptr)`, `lammps_close(void*)`,
//! `lammps_command(void*, const char*) -> char*`, `lammps_file(void*, const char*)`, `lammps_extract_global(void*, const char*)`,
//! `lammps_extract_atom(void*, const char*)`,
//! `lammps_extract_fix(void*, const char *id, int style, int type, int i, int j)`
//! (style 1 = per-atom; type 1 = vector_atom, 2 = array_atom).

use libloading::{Library, Symbol};
use std::ffi::{c_char, c_int, c_void, CString};
use std::path::PathBuf;

/// The soname Debian's libliggghts3 installs.
pub const SONAME: &str = "libliggghts.so.3";

/// Environment variable that names another library file to load instead.
pub const LIBRARY_ENV: &str = "PORETRAP_LIBLIGGGHTS";

#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    #[error("cannot load the LIGGGHTS library {name}: {source} (install Debian's libliggghts3, e.g. `apt-get install --no-install-recommends liggghts libliggghts-dev`, or set {LIBRARY_ENV} to its path)")]
    Load {
        name: String,
        source: libloading::Error,
    },
    #[error("LIGGGHTS library {name} lacks the C function {symbol}: {source}")]
    Symbol {
        name: String,
        symbol: &'static str,
        source: libloading::Error,
    },
    #[error("lammps_open_no_mpi returned no instance")]
    Open,
    #[error("LIGGGHTS: {0} contains a NUL byte")]
    Nul(String),
    #[error("LIGGGHTS has no per-atom quantity '{0}'")]
    NoAtomArray(String),
    #[error("LIGGGHTS has no per-atom fix property '{0}' (is `fix ... couple/cfd/force/implicit` in the deck?)")]
    NoFixArray(String),
}

/// The file name to load: `$PORETRAP_LIBLIGGGHTS` or the soname (found by the dynamic loader).
pub fn library_name() -> String {
    std::env::var(LIBRARY_ENV).unwrap_or_else(|_| SONAME.to_string())
}

/// Where the dynamic loader would find the library, for `poretrap doctor`: the override, or the
/// soname in the usual Debian library folders.
pub fn library_path() -> Option<PathBuf> {
    if let Ok(p) = std::env::var(LIBRARY_ENV) {
        let p = PathBuf::from(p);
        return p.exists().then_some(p);
    }
    [
        "/usr/lib/x86_64-linux-gnu",
        "/usr/lib/aarch64-linux-gnu",
        "/usr/lib64",
        "/usr/lib",
        "/usr/local/lib",
    ]
    .iter()
    .map(|d| PathBuf::from(d).join(SONAME))
    .find(|p| p.exists())
}

type OpenFn = unsafe extern "C" fn(c_int, *mut *mut c_char, *mut *mut c_void);
type CloseFn = unsafe extern "C" fn(*mut c_void);
type CommandFn = unsafe extern "C" fn(*mut c_void, *const c_char) -> *mut c_char;
type FileFn = unsafe extern "C" fn(*mut c_void, *const c_char);
type ExtractFn = unsafe extern "C" fn(*mut c_void, *const c_char) -> *mut c_void;
type ExtractFixFn =
    unsafe extern "C" fn(*mut c_void, *const c_char, c_int, c_int, c_int, c_int) -> *mut c_void;

/// One LIGGGHTS instance in this process.
pub struct Liggghts {
    handle: *mut c_void,
    close: CloseFn,
    command: CommandFn,
    file: FileFn,
    extract_global: ExtractFn,
    extract_atom: ExtractFn,
    extract_fix: ExtractFixFn,
    // Keeps the function pointers valid; dropped last.
    _lib: Library,
}

fn symbol<T: Copy>(lib: &Library, name: &str, sym: &'static str) -> Result<T, ApiError> {
    // SAFETY: the types above are the prototypes of library.h.
    let s: Symbol<T> = unsafe { lib.get(sym.as_bytes()) }.map_err(|source| ApiError::Symbol {
        name: name.to_string(),
        symbol: sym,
        source,
    })?;
    Ok(*s)
}

impl Liggghts {
    /// Loads the library and opens an instance with command-line `args` (e.g. `-screen FILE
    /// -log FILE`; `-screen none` crashes 3.8.0's mesh code, so always give a file).
    pub fn open(args: &[String]) -> Result<Liggghts, ApiError> {
        let name = library_name();
        // SAFETY: loading a shared library runs its initialisers; libliggghts has no unusual ones.
        let lib = unsafe { Library::new(&name) }.map_err(|source| ApiError::Load {
            name: name.clone(),
            source,
        })?;
        let open: OpenFn = symbol(&lib, &name, "lammps_open_no_mpi")?;
        let close: CloseFn = symbol(&lib, &name, "lammps_close")?;
        let command: CommandFn = symbol(&lib, &name, "lammps_command")?;
        let file: FileFn = symbol(&lib, &name, "lammps_file")?;
        let extract_global: ExtractFn = symbol(&lib, &name, "lammps_extract_global")?;
        let extract_atom: ExtractFn = symbol(&lib, &name, "lammps_extract_atom")?;
        let extract_fix: ExtractFixFn = symbol(&lib, &name, "lammps_extract_fix")?;
        let mut owned: Vec<CString> = std::iter::once("liggghts".to_string())
            .chain(args.iter().cloned())
            .map(|a| CString::new(a.clone()).map_err(|_| ApiError::Nul(a)))
            .collect::<Result<_, _>>()?;
        let mut argv: Vec<*mut c_char> = owned.iter_mut().map(|c| c.as_ptr() as *mut _).collect();
        let mut handle = std::ptr::null_mut();
        // SAFETY: argv lives across the call; LAMMPS copies what it keeps.
        unsafe { open(argv.len() as c_int, argv.as_mut_ptr(), &mut handle) };
        if handle.is_null() {
            return Err(ApiError::Open);
        }
        Ok(Liggghts {
            handle,
            close,
            command,
            file,
            extract_global,
            extract_atom,
            extract_fix,
            _lib: lib,
        })
    }

    /// Executes one input line. An error inside LIGGGHTS ends the process (its `exit()`).
    pub fn command(&mut self, line: &str) -> Result<(), ApiError> {
        let c = CString::new(line).map_err(|_| ApiError::Nul(line.to_string()))?;
        // SAFETY: valid handle and NUL-terminated string; the returned pointer is not freed by
        // the caller in LAMMPS' interface (it points into LIGGGHTS' own buffers).
        unsafe { (self.command)(self.handle, c.as_ptr()) };
        Ok(())
    }

    /// Executes an input file (`lammps_file`; `include` inside `lammps_command` would only
    /// queue it).
    pub fn file(&mut self, path: &str) -> Result<(), ApiError> {
        let c = CString::new(path).map_err(|_| ApiError::Nul(path.to_string()))?;
        // SAFETY: valid handle and NUL-terminated path.
        unsafe { (self.file)(self.handle, c.as_ptr()) };
        Ok(())
    }

    /// Number of atoms owned by this process (`nlocal`).
    pub fn nlocal(&mut self) -> usize {
        let name = CString::new("nlocal").expect("static");
        // SAFETY: "nlocal" is an int* into the Atom class.
        let p = unsafe { (self.extract_global)(self.handle, name.as_ptr()) } as *const c_int;
        if p.is_null() {
            0
        } else {
            // SAFETY: non-null pointer to an int.
            unsafe { *p }.max(0) as usize
        }
    }

    fn atom_ptr(&mut self, name: &str) -> Result<*mut c_void, ApiError> {
        let c = CString::new(name).map_err(|_| ApiError::Nul(name.to_string()))?;
        // SAFETY: valid handle and name.
        let p = unsafe { (self.extract_atom)(self.handle, c.as_ptr()) };
        if p.is_null() {
            Err(ApiError::NoAtomArray(name.to_string()))
        } else {
            Ok(p)
        }
    }

    /// Atom tags (`id`, int per atom), length `n`.
    ///
    /// # Safety
    /// `n` must not exceed `nlocal()`, and the slice must be dropped before the next command.
    pub unsafe fn tags(&mut self, n: usize) -> Result<&mut [c_int], ApiError> {
        let p = self.atom_ptr("id")? as *mut c_int;
        Ok(std::slice::from_raw_parts_mut(p, n))
    }

    /// A per-atom scalar (`radius`, `rmass`), length `n`.
    ///
    /// # Safety
    /// As [`Liggghts::tags`].
    pub unsafe fn atom_scalar(&mut self, name: &str, n: usize) -> Result<&mut [f64], ApiError> {
        let p = self.atom_ptr(name)? as *mut f64;
        Ok(std::slice::from_raw_parts_mut(p, n))
    }

    /// A per-atom 3-vector (`x`, `v`, `omega`): LAMMPS stores `double**` rows over one
    /// contiguous block, so row 0 starts the `3 n` values.
    ///
    /// # Safety
    /// As [`Liggghts::tags`].
    pub unsafe fn atom_vec3(&mut self, name: &str, n: usize) -> Result<&mut [f64], ApiError> {
        let rows = self.atom_ptr(name)? as *mut *mut f64;
        if n == 0 {
            return Ok(&mut []);
        }
        Ok(std::slice::from_raw_parts_mut(*rows, 3 * n))
    }

    fn fix_ptr(&mut self, id: &str, kind: c_int) -> Result<*mut c_void, ApiError> {
        let c = CString::new(id).map_err(|_| ApiError::Nul(id.to_string()))?;
        // SAFETY: valid handle; style 1 (per-atom), type `kind`.
        let p = unsafe { (self.extract_fix)(self.handle, c.as_ptr(), 1, kind, 0, 0) };
        if p.is_null() {
            Err(ApiError::NoFixArray(id.to_string()))
        } else {
            Ok(p)
        }
    }

    /// A per-atom scalar property of a fix (`vector_atom`, e.g. `Ksl`), length `n`.
    ///
    /// # Safety
    /// As [`Liggghts::tags`].
    pub unsafe fn fix_scalar(&mut self, id: &str, n: usize) -> Result<&mut [f64], ApiError> {
        let p = self.fix_ptr(id, 1)? as *mut f64;
        Ok(std::slice::from_raw_parts_mut(p, n))
    }

    /// A per-atom 3-vector property of a fix (`array_atom`, e.g. `uf`), `3 n` values.
    ///
    /// # Safety
    /// As [`Liggghts::tags`]; fix property/atom arrays are contiguous like `x`.
    pub unsafe fn fix_vec3(&mut self, id: &str, n: usize) -> Result<&mut [f64], ApiError> {
        let rows = self.fix_ptr(id, 2)? as *mut *mut f64;
        if n == 0 {
            return Ok(&mut []);
        }
        Ok(std::slice::from_raw_parts_mut(*rows, 3 * n))
    }
}

impl Drop for Liggghts {
    fn drop(&mut self) {
        // SAFETY: the handle came from lammps_open_no_mpi and is closed once.
        unsafe { (self.close)(self.handle) };
    }
}
