//! Property tests (fixed seeds) of the output/input conflict check: every spelling of a file
//! (`./x`, `a/../x`, a symlink, a hard link, a trailing `/` or `/.`) is the same file, so
//! no output can be an input or another output; distinct files never conflict.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use embroider_cli::paths::{Role, find_conflict};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn config(seed: u64) -> ProptestConfig {
    ProptestConfig {
        cases: 128,
        rng_seed: RngSeed::Fixed(seed),
        ..ProptestConfig::default()
    }
}

/// `x` with a hard link `hx`, symlinks `lx -> x` and `llx -> lx`, folders `a/b` with a
/// symlink `la -> a`, and another file `y`; `new` does not exist.
fn fixture() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("embroider-paths-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("a/b")).unwrap();
        std::fs::write(dir.join("x"), "design").unwrap();
        std::fs::write(dir.join("y"), "another").unwrap();
        std::fs::hard_link(dir.join("x"), dir.join("hx")).unwrap();
        std::os::unix::fs::symlink("x", dir.join("lx")).unwrap();
        std::os::unix::fs::symlink("lx", dir.join("llx")).unwrap();
        std::os::unix::fs::symlink("a", dir.join("la")).unwrap();
        dir
    })
}

/// Folder detours that end where they started.
const DETOURS: [&str; 5] = [".", "a/..", "a/b/../..", "la/..", "a/./b/../.."];

/// A spelling of `name` in the fixture: detours, the name, a trailing component.
fn spelling(names: &'static [&'static str]) -> impl Strategy<Value = PathBuf> {
    (
        prop::collection::vec(prop::sample::select(&DETOURS[..]), 0..4),
        prop::sample::select(names),
        prop::sample::select(&["", "/", "/."][..]),
    )
        .prop_map(|(detours, name, tail)| {
            let mut p = fixture().to_path_buf();
            for d in detours {
                p.push(d);
            }
            PathBuf::from(format!("{}{tail}", p.join(name).display()))
        })
}

const X: &[&str] = &["x", "hx", "lx", "llx"];
const NEW: &[&str] = &["new"];
const Y: &[&str] = &["y"];

proptest! {
    #![proptest_config(config(0x0a7e_0001))]

    #[test]
    fn an_output_spelled_otherwise_is_still_the_input(input in spelling(X), output in spelling(X)) {
        let c = find_conflict(
            &[Role::new("the input design", &input)],
            &[Role::new("-o", &output)],
        );
        let c = c.expect("refused");
        prop_assert!(c.other_is_input);
        prop_assert_eq!(&c.output.path, &output);
    }

    #[test]
    fn two_outputs_spelled_otherwise_are_one_file(
        first in spelling(X),
        second in spelling(X),
        new_first in spelling(NEW),
        new_second in spelling(NEW),
    ) {
        for (a, b) in [(&first, &second), (&new_first, &new_second)] {
            let c = find_conflict(&[], &[Role::new("-o", a), Role::new("--preview", b)]);
            let c = c.expect("refused");
            prop_assert!(!c.other_is_input);
            prop_assert_eq!(&c.other.path, a);
        }
    }

    #[test]
    fn distinct_files_do_not_conflict(x in spelling(X), y in spelling(Y), new in spelling(NEW)) {
        let inputs = [Role::new("the input design", &x)];
        prop_assert!(find_conflict(&inputs, &[Role::new("-o", &y), Role::new("--svg", &new)]).is_none());
        prop_assert!(find_conflict(&[], &[Role::new("-o", &x), Role::new("--svg", &y)]).is_none());
    }
}
