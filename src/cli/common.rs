//! Options and helpers every command shares: --threads and --quiet, sizes and points on the
//! command line, the thread pool.

use clap::Args;
use glam::UVec2;
use parallax::{Error, Result};

/// Options every subcommand takes.
#[derive(Args, Clone, Copy)]
pub struct Common {
    /// Worker threads (default: all cores). Output does not depend on it.
    #[arg(long, global = true)]
    pub threads: Option<usize>,
    /// No progress bar or summary.
    #[arg(long, short, global = true)]
    pub quiet: bool,
}

pub fn parse_resolution(s: &str) -> std::result::Result<UVec2, String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or("expected WxH, e.g. 800x600")?;
    let w: u32 = w.trim().parse().map_err(|_| format!("bad width \"{w}\""))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("bad height \"{h}\""))?;
    if w == 0 || h == 0 {
        return Err("width and height must be > 0".into());
    }
    Ok(UVec2::new(w, h))
}

pub fn parse_point(s: &str) -> std::result::Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|_| format!("bad number \"{x}\""))
        })
        .collect::<std::result::Result<_, _>>()?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([x, y, z]),
        _ => Err("expected X,Y,Z (three finite numbers)".into()),
    }
}

pub fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err(Error::msg("--threads must be > 0"));
        }
        builder = builder.num_threads(n);
    }
    let pool = builder
        .build()
        .map_err(|e| Error::msg(format!("cannot start threads: {e}")))?;
    Ok(pool.install(f))
}

/// Makes glibc's malloc return freed image buffers to the system. By default it raises its
/// mmap threshold each time a large block is freed, after which blocks of films and SSIM
/// planes come from the heap and stay with the process when freed: `reproduce`, whose second
/// stage follows the first, then peaked at twice the memory of either stage (6.1 against
/// 3.1 GB at 800×600). A fixed threshold (glibc's own default, 128 KiB) keeps every block
/// that size or larger in its own mapping, unmapped when freed. Only the display commands
/// set it: a single render has nothing to give back and paid 3-4% for the fresh mappings.
pub fn release_freed_memory_to_the_system() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets an allocator parameter; it is called before any thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 128 * 1024);
    }
}
