//! `pcsim cache`: where the cache of earlier commands' work is, what it holds, and clearing it;
//! and the cache of catenary modes every command of this process uses.

use crate::common::CliError;
use pcs_sim::cache::DiskCache;

/// Show or clear the cache of earlier commands' work: the catenary modes (eigen-solutions),
/// the study's identified models and learned maps. The cache changes no result: what is read
/// from it is what would be computed, to the bit.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "The cache directory is PCSIM_CACHE_DIR, else the platform's cache directory \
                  (~/.cache/pcsim on Linux). PCSIM_CACHE=off turns the cache off for every \
                  command; PCSIM_CACHE_MAX_MB sets its size (default 256 MiB, the entries used \
                  least recently removed first). Entries of another build of pcsim are never \
                  read and are replaced when written again."
)]
pub struct CacheArgs {
    #[command(subcommand)]
    action: Option<CacheAction>,
}

#[derive(Debug, clap::Subcommand)]
enum CacheAction {
    /// Show the cache directory, its entries by kind with their sizes, and the total (the
    /// default).
    Show,
    /// Remove the cache's entries and unfinished writes; any other file in the directory is
    /// left alone.
    Clear,
}

/// The id of this build for the cache: the version and a hash of the executable's bytes, so
/// that every rebuild invalidates the cache (`None` when the executable cannot be read: no
/// cache).
pub fn build_id() -> Option<String> {
    let exe = std::env::current_exe().ok()?;
    pcs_sim::cache::build_id_of(
        &format!("pcsim {} executable", env!("CARGO_PKG_VERSION")),
        &exe,
    )
}

/// Makes the environment's cache ([`DiskCache::from_env`]) the store of catenary modes of
/// every command of this process, made when the first catenary is built.
pub fn use_for_modes() {
    pcs_sim::cache::set_mode_store_with(|| DiskCache::from_env(build_id()?));
}

/// Prints the warnings of the store of catenary modes (a corrupt entry, entries that could
/// not be written), if it was made.
pub fn print_mode_warnings() {
    if let Some(c) = pcs_sim::cache::mode_store_if_made() {
        for w in c.take_warnings() {
            eprintln!("warning: {w}");
        }
    }
}

fn mib(bytes: u64) -> String {
    format!("{:.1} MiB", bytes as f64 / (1u64 << 20) as f64)
}

/// What each kind of entry is, for the listing.
fn kind_text(kind: &str) -> &'static str {
    match kind {
        pcs_sim::cache::MODES_KIND => "catenary modes (eigen-solutions of a line's beam or window)",
        "models" => "identified models (step and frequency responses)",
        "step-response" => "identified step responses",
        "learned" => "learned line maps and their trips",
        _ => "entries of another pcsim version",
    }
}

/// `pcsim cache [show|clear]`.
pub fn cache(args: &CacheArgs) -> Result<(), CliError> {
    let dir = match std::env::var_os("PCSIM_CACHE_DIR").filter(|v| !v.is_empty()) {
        Some(d) => std::path::PathBuf::from(d),
        None => pcs_sim::cache::default_dir().ok_or_else(|| {
            CliError::Input(
                "no cache directory: PCSIM_CACHE_DIR is not set and neither is HOME \
                 (LOCALAPPDATA on Windows); set PCSIM_CACHE_DIR to a directory"
                    .to_string(),
            )
        })?,
    };
    let off = DiskCache::disabled_by_env();
    let cache = DiskCache::new(&dir, build_id().unwrap_or_default());
    match args.action {
        None | Some(CacheAction::Show) => {
            let (kinds, (tmp_n, tmp_b)) = cache
                .usage()
                .map_err(|e| CliError::Other(anyhow::anyhow!("reading {}: {e}", dir.display())))?;
            println!(
                "cache directory {}{}",
                dir.display(),
                if off {
                    " (off: PCSIM_CACHE turns it off; the entries are kept)"
                } else {
                    ""
                }
            );
            if kinds.is_empty() && tmp_n == 0 {
                println!("  no entries");
                return Ok(());
            }
            let (mut n, mut b) = (tmp_n, tmp_b);
            for k in &kinds {
                let other = k.entries - k.of_this_build;
                println!(
                    "  {:<14} {:>5} {:<8} {:>10}  {}{}",
                    k.kind,
                    k.entries,
                    if k.entries == 1 { "entry" } else { "entries" },
                    mib(k.bytes),
                    kind_text(&k.kind),
                    if other > 0 {
                        format!("; {other} of another build")
                    } else {
                        String::new()
                    }
                );
                (n, b) = (n + k.entries, b + k.bytes);
            }
            if tmp_n > 0 {
                println!(
                    "  {:<14} {:>5} {:<8} {:>10}  unfinished writes (removed when an hour old)",
                    "temporary",
                    tmp_n,
                    if tmp_n == 1 { "file" } else { "files" },
                    mib(tmp_b)
                );
            }
            println!("  {:<14} {:>5} {:<8} {:>10}", "total", n, "files", mib(b));
        }
        Some(CacheAction::Clear) => {
            let (n, b) = cache.clear().map_err(|e| {
                CliError::Other(anyhow::anyhow!(
                    "clearing the cache in {}: {e}",
                    dir.display()
                ))
            })?;
            println!(
                "cache directory {}: {n} {} removed ({})",
                dir.display(),
                if n == 1 { "file" } else { "files" },
                mib(b)
            );
        }
    }
    Ok(())
}
