//! Value files (SPEC §7): round trip, same learner → same bytes, atomic
//! save, and every kind of bad file rejected with a message saying which,
//! without the file being touched.

use peg_learner::values::{self, Origin, ValueFileError, init_or_load, load, save, values_path};
use peg_learner::{Coding, Learner, Rates, State};
use std::fs;
use std::path::Path;

const ID: &str = "sim3:1f2e3d";

fn draws(seed: u64) -> impl FnMut() -> f64 {
    let mut x = seed | 1;
    move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn trained(seed: u64) -> Learner {
    let mut l = Learner::new_random(Rates::THESIS, draws(seed));
    let s = |i| State::from_index(i).unwrap();
    for i in 0..500usize {
        l.update(s(i % 301), i % 8, (i % 7) as f64 - 3.0, s((i * 7) % 301))
            .unwrap();
    }
    l
}

fn saved(dir: &Path, role: &str) -> (std::path::PathBuf, Learner) {
    let path = values_path(dir, role);
    let l = trained(7);
    save(&path, &l, ID, role).unwrap();
    (path, l)
}

/// Loads `bytes` written to a file and returns the error message; checks
/// the file is unchanged afterwards.
fn reject(bytes: &[u8]) -> (ValueFileError, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("evader.values");
    fs::write(&path, bytes).unwrap();
    let err = load(&path, ID, "evader", Rates::THESIS, Coding::Thesis).unwrap_err();
    assert_eq!(fs::read(&path).unwrap(), bytes, "the file was touched");
    assert_eq!(err.path(), path);
    let msg = err.to_string();
    assert!(msg.starts_with(&path.display().to_string()), "{msg}");
    (err, msg)
}

fn good_bytes() -> Vec<u8> {
    values::encode(&trained(7), ID, "evader").unwrap()
}

#[test]
fn round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let (path, l) = saved(dir.path(), "evader");
    assert_eq!(path, dir.path().join("evader.values"));
    let back = load(&path, ID, "evader", Rates::THESIS, Coding::Thesis).unwrap();
    assert_eq!(back, l);
    let file = values::read(&path).unwrap();
    assert_eq!(file.identity, ID);
    assert_eq!(file.role, "evader");
    // Only the value file is left: the temporary was renamed.
    let names: Vec<_> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("evader.values")]);
}

#[test]
fn same_learner_same_bytes() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let (pa, _) = saved(a.path(), "pursuer");
    let (pb, _) = saved(b.path(), "pursuer");
    assert_eq!(fs::read(pa).unwrap(), fs::read(pb).unwrap());
    assert_ne!(
        values::encode(&trained(7), ID, "pursuer").unwrap(),
        values::encode(&trained(8), ID, "pursuer").unwrap()
    );
}

#[test]
fn save_replaces_and_creates_the_folder() {
    let dir = tempfile::tempdir().unwrap();
    let path = values_path(&dir.path().join("new/sub"), "rover");
    save(&path, &trained(1), ID, "rover").unwrap();
    let l2 = trained(2);
    save(&path, &l2, ID, "rover").unwrap();
    assert_eq!(
        load(&path, ID, "rover", Rates::THESIS, Coding::Thesis).unwrap(),
        l2
    );
}

#[test]
fn failed_save_leaves_the_old_file() {
    let dir = tempfile::tempdir().unwrap();
    let (path, l) = saved(dir.path(), "evader");
    let before = fs::read(&path).unwrap();
    let long = "x".repeat(values::MAX_NAME + 1);
    let err = save(&path, &l, &long, "evader").unwrap_err();
    assert!(
        err.to_string()
            .contains("scenario identity is 4097 bytes long"),
        "{err}"
    );
    assert_eq!(fs::read(&path).unwrap(), before);
    assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn bad_magic() {
    let mut b = good_bytes();
    b[0] = b'X';
    let (e, msg) = reject(&b);
    assert!(matches!(e, ValueFileError::NotValueFile { .. }));
    assert!(msg.ends_with("not a peg value file (bad magic)"), "{msg}");
    let (e, _) = reject(b"hello, world");
    assert!(matches!(e, ValueFileError::NotValueFile { .. }));
}

#[test]
fn wrong_version() {
    let mut b = good_bytes();
    b[8..12].copy_from_slice(&2u32.to_le_bytes());
    let (e, msg) = reject(&b);
    assert!(matches!(
        e,
        ValueFileError::UnsupportedVersion { found: 2, .. }
    ));
    assert!(
        msg.ends_with("unsupported value file version 2 (expected 1)"),
        "{msg}"
    );
}

#[test]
fn wrong_shape() {
    let mut b = good_bytes();
    b[12..16].copy_from_slice(&300u32.to_le_bytes());
    let (e, msg) = reject(&b);
    assert!(matches!(
        e,
        ValueFileError::WrongShape {
            states: 300,
            actions: 8,
            ..
        }
    ));
    assert!(
        msg.ends_with(
            "wrong shape: 300 states x 8 actions, expected 301 (thesis coding) or 256 (radii coding) x 8"
        ),
        "{msg}"
    );
    let mut b = good_bytes();
    b[16..20].copy_from_slice(&9u32.to_le_bytes());
    let (_, msg) = reject(&b);
    assert!(msg.contains("301 states x 9 actions"), "{msg}");
}

#[test]
fn truncated() {
    let b = good_bytes();
    let full = b.len();
    let (e, msg) = reject(&b[..full - 1]);
    assert!(matches!(
        e,
        ValueFileError::Truncated {
            at_least: false,
            ..
        }
    ));
    assert!(
        msg.ends_with(&format!(
            "truncated value file ({} bytes, expected {full})",
            full - 1
        )),
        "{msg}"
    );
    for cut in [0, 3, 8, 11, 20, 36, 41, 60, 1000] {
        let (e, msg) = reject(&b[..cut]);
        assert!(
            matches!(e, ValueFileError::Truncated { .. }),
            "cut {cut}: {msg}"
        );
        assert!(msg.contains("truncated"), "{msg}");
    }
    let (_, msg) = reject(&[]);
    assert!(
        msg.contains("truncated value file (0 bytes, expected at least"),
        "{msg}"
    );
}

#[test]
fn damaged() {
    let b = good_bytes();
    // A flipped bit in the table, in rho, in a name, in alpha, in the digest.
    for at in [b.len() / 2, 70, 42, 21, b.len() - 1] {
        let mut d = b.clone();
        d[at] ^= 0x10;
        let (e, msg) = reject(&d);
        assert!(
            matches!(e, ValueFileError::ChecksumMismatch { .. }),
            "byte {at}: {msg}"
        );
        assert!(
            msg.ends_with("damaged value file (checksum mismatch)"),
            "{msg}"
        );
    }
    let mut long = b.clone();
    long.push(0);
    let (e, msg) = reject(&long);
    assert!(matches!(e, ValueFileError::Damaged { .. }));
    assert!(
        msg.ends_with("damaged value file (1 bytes after the end)"),
        "{msg}"
    );
    let mut bad_len = b.clone();
    bad_len[36..40].copy_from_slice(&u32::MAX.to_le_bytes());
    let (_, msg) = reject(&bad_len);
    assert!(
        msg.contains("scenario identity length 4294967295 exceeds 4096"),
        "{msg}"
    );
}

#[test]
fn far_too_long_file() {
    let mut b = good_bytes();
    b.resize(values::MAX_FILE_LEN + 10, 0);
    let (e, msg) = reject(&b);
    assert!(matches!(e, ValueFileError::Damaged { .. }));
    assert!(msg.contains("longer than any value file"), "{msg}");
    let junk = vec![7u8; values::MAX_FILE_LEN + 10];
    let (e, _) = reject(&junk);
    assert!(matches!(e, ValueFileError::NotValueFile { .. }));
}

#[test]
fn another_scenario() {
    let b = values::encode(&trained(7), "sim4:aaaa", "evader").unwrap();
    let (e, msg) = reject(&b);
    assert!(matches!(e, ValueFileError::OtherScenario { .. }));
    assert!(
        msg.ends_with(&format!(
            "from another scenario (file: `sim4:aaaa`, expected: `{ID}`)"
        )),
        "{msg}"
    );
}

#[test]
fn another_role() {
    let b = values::encode(&trained(7), ID, "pursuer").unwrap();
    let (e, msg) = reject(&b);
    assert!(matches!(e, ValueFileError::OtherRole { .. }));
    assert!(
        msg.ends_with("is for role `pursuer`, expected `evader`"),
        "{msg}"
    );
}

#[test]
fn other_rates() {
    let dir = tempfile::tempdir().unwrap();
    let (path, _) = saved(dir.path(), "evader");
    let before = fs::read(&path).unwrap();
    let err = load(
        &path,
        ID,
        "evader",
        Rates::new(0.5, 0.01).unwrap(),
        Coding::Thesis,
    )
    .unwrap_err();
    assert!(matches!(err, ValueFileError::RatesDiffer { .. }));
    assert!(
        err.to_string().ends_with(
            "learned with alpha = 0.3, beta = 0.01, but this game uses alpha = 0.5, beta = 0.01"
        ),
        "{err}"
    );
    assert_eq!(fs::read(&path).unwrap(), before);
}

/// Re-seals `bytes` with a correct checksum after editing them.
fn reseal(mut bytes: Vec<u8>) -> Vec<u8> {
    use sha2::{Digest, Sha256};
    let n = bytes.len() - 32;
    let d = Sha256::digest(&bytes[..n]);
    bytes[n..].copy_from_slice(&d);
    bytes
}

#[test]
fn non_finite_value_with_a_valid_checksum() {
    let b = good_bytes();
    let rho_at = 36 + 4 + ID.len() + 4 + "evader".len();
    let mut d = b.clone();
    let at = rho_at + 8 + (3 * 8 + 2) * 8; // R(3, 2)
    d[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    let (e, msg) = reject(&reseal(d));
    assert!(matches!(e, ValueFileError::NonFinite { .. }));
    assert!(msg.ends_with("holds a non-finite value R(3, 2)"), "{msg}");
    let mut d = b.clone();
    d[rho_at..rho_at + 8].copy_from_slice(&f64::INFINITY.to_le_bytes());
    let (_, msg) = reject(&reseal(d));
    assert!(
        msg.ends_with("holds a non-finite average reward rho"),
        "{msg}"
    );
}

#[test]
fn missing_file_is_a_read_error_for_load() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("evader.values");
    let err = load(&path, ID, "evader", Rates::THESIS, Coding::Thesis).unwrap_err();
    assert!(matches!(err, ValueFileError::Read { .. }));
    assert!(err.to_string().contains("cannot read value file"), "{err}");
}

#[test]
fn init_or_load_policy() {
    let dir = tempfile::tempdir().unwrap();
    let path = values_path(dir.path(), "evader");
    // The evader's learner at `path` for the thesis's coding; `fresh`:
    // start over whatever the file holds.
    let start = |fresh| {
        init_or_load(
            &path,
            ID,
            "evader",
            Rates::THESIS,
            Coding::Thesis,
            fresh,
            draws(3),
        )
    };
    // No file: new values from the draws; nothing written.
    let (l, origin) = start(false).unwrap();
    assert_eq!(origin, Origin::New);
    assert_eq!(l, Learner::new_random(Rates::THESIS, draws(3)));
    assert!(!path.exists());
    // A saved file is loaded.
    let t = trained(9);
    save(&path, &t, ID, "evader").unwrap();
    let (l, origin) = start(false).unwrap();
    assert_eq!((l, origin), (t, Origin::Loaded));
    // A damaged file is an error and stays as it is...
    let mut bytes = fs::read(&path).unwrap();
    bytes[100] ^= 1;
    fs::write(&path, &bytes).unwrap();
    let err = start(false).unwrap_err();
    assert!(matches!(err, ValueFileError::ChecksumMismatch { .. }));
    assert_eq!(fs::read(&path).unwrap(), bytes);
    // ...unless the caller starts over on purpose.
    let (l, origin) = start(true).unwrap();
    assert_eq!(origin, Origin::Fresh);
    assert_eq!(l, Learner::new_random(Rates::THESIS, draws(3)));
    assert_eq!(fs::read(&path).unwrap(), bytes);
}

#[test]
fn radii_files_round_trip_and_codings_refuse_each_other() {
    let dir = tempfile::tempdir().unwrap();
    let path = values_path(dir.path(), "evader");
    let mut l = Learner::new_random_coded(Coding::Radii, Rates::THESIS, draws(5));
    for i in 0..300usize {
        let s = State::from_radii((i * 37 % 256) as u8);
        let next = State::from_radii((i * 11 % 256) as u8);
        l.update(s, i % 8, (i % 5) as f64 - 2.0, next).unwrap();
    }
    save(&path, &l, ID, "evader").unwrap();
    let bytes = fs::read(&path).unwrap();
    // Header: 256 states; the body is 256 x 8 values.
    assert_eq!(u32::from_le_bytes(bytes[12..16].try_into().unwrap()), 256);
    assert_eq!(bytes, values::encode(&l, ID, "evader").unwrap());
    let back = load(&path, ID, "evader", Rates::THESIS, Coding::Radii).unwrap();
    assert_eq!(back, l);
    assert_eq!(back.coding(), Coding::Radii);

    let err = load(&path, ID, "evader", Rates::THESIS, Coding::Thesis).unwrap_err();
    assert!(matches!(err, ValueFileError::OtherCoding { .. }), "{err}");
    let msg = err.to_string();
    assert!(msg.starts_with(&path.display().to_string()), "{msg}");
    assert!(
        msg.contains("`radii` state coding (256 states)")
            && msg.contains("learning.state = \"thesis\"")
            && msg.contains("(301 states)"),
        "{msg}"
    );
    let thesis = values_path(dir.path(), "rover");
    save(&thesis, &trained(3), ID, "rover").unwrap();
    let err = load(&thesis, ID, "rover", Rates::THESIS, Coding::Radii).unwrap_err();
    assert!(
        err.to_string()
            .contains("`thesis` state coding (301 states)"),
        "{err}"
    );
    // A fresh radii learner is what init_or_load makes without a file.
    let none = values_path(dir.path(), "pursuer");
    let (l, origin) = init_or_load(
        &none,
        ID,
        "pursuer",
        Rates::THESIS,
        Coding::Radii,
        false,
        draws(1),
    )
    .unwrap();
    assert_eq!((l.coding(), origin), (Coding::Radii, Origin::New));
}
