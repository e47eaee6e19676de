//! Every input kept in `fuzz/regressions/` (crashers the fuzzers found, and seeds) runs through
//! the fuzz targets' entry points: each must return, never panic.

use std::path::PathBuf;

#[test]
fn fuzz_regressions_do_not_panic() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/regressions");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let data = std::fs::read(&path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with("config") {
            slicc::fuzzing::config_bytes(&data);
        } else if name.starts_with("checkpoint") {
            slicc::fuzzing::checkpoint_bytes(&data);
        } else {
            continue;
        }
        n += 1;
    }
    assert!(n > 0, "no regression inputs in {}", dir.display());
}
