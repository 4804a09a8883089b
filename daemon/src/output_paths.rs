//! Output paths checked before a command does any work: no output may be one of the
//! command's inputs, a link to one, or another of its outputs (`grasps export lib.json
//! --out lib.json` would replace the library with its export), and each output file's
//! folder must exist, so that a long computation does not end in "no such directory".

use anyhow::{bail, Result};
use std::path::{Path, PathBuf};

/// One path argument of a command: the option that named it and the path.
#[derive(Debug, Clone, Copy)]
pub struct PathArg<'a> {
    /// The option as the user typed it (`--out`, `LIBRARY`).
    pub option: &'static str,
    /// The path given.
    pub path: &'a Path,
}

impl<'a> PathArg<'a> {
    /// `path`, named by `option`.
    pub fn new(option: &'static str, path: &'a Path) -> Self {
        Self { option, path }
    }
}

/// What a path refers to: the file's device and inode when it exists (links followed), and
/// the absolute path with its folder's links resolved.
#[derive(Debug, PartialEq)]
struct Identity {
    inode: Option<(u64, u64)>,
    resolved: PathBuf,
}

fn identity(path: &Path) -> Identity {
    use std::os::unix::fs::MetadataExt;
    let inode = std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()));
    let resolved = std::fs::canonicalize(path).unwrap_or_else(|_| {
        let parent = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let parent = std::fs::canonicalize(parent).unwrap_or_else(|_| parent.to_path_buf());
        parent.join(path.file_name().unwrap_or_default())
    });
    Identity { inode, resolved }
}

impl Identity {
    fn same_as(&self, other: &Identity) -> bool {
        matches!((self.inode, other.inode), (Some(a), Some(b)) if a == b)
            || self.resolved == other.resolved
    }
}

/// Refuses `outputs` that are one of `inputs` or of each other (by inode, so links and
/// other spellings count), or whose folder does not exist. Outputs that are folders (the
/// views a command exports) are only checked against the others.
pub(crate) fn check(
    inputs: &[PathArg],
    outputs: &[PathArg],
    output_folders: &[PathArg],
) -> Result<()> {
    let ids_in: Vec<Identity> = inputs.iter().map(|a| identity(a.path)).collect();
    let all_out: Vec<&PathArg> = outputs.iter().chain(output_folders).collect();
    let ids_out: Vec<Identity> = all_out.iter().map(|a| identity(a.path)).collect();
    for (k, (out, id)) in all_out.iter().zip(&ids_out).enumerate() {
        if let Some(input) = inputs
            .iter()
            .zip(&ids_in)
            .find_map(|(a, i)| id.same_as(i).then_some(a))
        {
            bail!(
                "{} {} is the same file as the input {} {}: refusing to overwrite an input",
                out.option,
                out.path.display(),
                input.option,
                input.path.display()
            );
        }
        if let Some(other) = all_out[..k]
            .iter()
            .zip(&ids_out[..k])
            .find_map(|(a, i)| id.same_as(i).then_some(a))
        {
            bail!(
                "{} {} and {} {} are the same file: give each output its own path",
                other.option,
                other.path.display(),
                out.option,
                out.path.display()
            );
        }
    }
    for out in outputs {
        if out.path.is_dir() {
            bail!(
                "{} {}: is a folder; give a file path",
                out.option,
                out.path.display()
            );
        }
        let folder = match out.path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if !folder.is_dir() {
            bail!(
                "{} {}: folder {} does not exist",
                out.option,
                out.path.display(),
                folder.display()
            );
        }
    }
    Ok(())
}

/// A string argument that names a file when one exists at it (`--pen` and `--stations`
/// also take built-in names): the path to check, if any.
pub(crate) fn if_file(value: &str) -> Option<&Path> {
    let path = Path::new(value);
    path.is_file().then_some(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("pinpoint-outpaths-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn an_output_over_an_input_is_refused_however_it_is_spelled() {
        let d = dir("input");
        let input = d.join("lib.json");
        std::fs::write(&input, "{}").unwrap();
        let link = d.join("link.json");
        std::os::unix::fs::symlink(&input, &link).unwrap();
        let hard = d.join("hard.json");
        std::fs::hard_link(&input, &hard).unwrap();
        let dotted = d.join(".").join("lib.json");
        for out in [&input, &link, &hard, &dotted] {
            let e = check(
                &[PathArg::new("LIBRARY", &input)],
                &[PathArg::new("--out", out)],
                &[],
            )
            .unwrap_err()
            .to_string();
            assert!(e.contains("--out") && e.contains("LIBRARY"), "{e}");
        }
        // A new file beside it is fine.
        check(
            &[PathArg::new("LIBRARY", &input)],
            &[PathArg::new("--out", &d.join("export.json"))],
            &[],
        )
        .unwrap();
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn two_outputs_on_one_path_and_missing_folders_are_refused() {
        let d = dir("outputs");
        let a = d.join("a.bin");
        let e = check(
            &[],
            &[
                PathArg::new("--out", &a),
                PathArg::new("--stations-out", &a),
            ],
            &[],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("--out") && e.contains("--stations-out"), "{e}");
        let e = check(&[], &[PathArg::new("--out", &d.join("no/such/a.bin"))], &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("does not exist"), "{e}");
        let e = check(&[], &[PathArg::new("--out", &d)], &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a folder"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
