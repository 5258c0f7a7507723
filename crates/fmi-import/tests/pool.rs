//! `FmuPool`: one open `Fmu` per file version, shared by consecutive instances.

mod common;

use std::sync::Arc;

use common::*;
use vbww_fmi_import::FmuPool;

#[test]
fn a_pool_shares_one_open_fmu_per_file_and_reopens_a_rewritten_one() {
    let path = fmu(Variant::SMALL, "pooled.fmu");
    let pool = FmuPool::new();
    let first = pool.open(&path).unwrap();
    let again = pool.open(&path).unwrap();
    assert!(
        Arc::ptr_eq(&first, &again),
        "the second open was not shared"
    );
    assert_eq!(pool.len(), 1);
    // Instances of the shared Fmu run in one loaded library, one after another and side
    // by side.
    let a = first.instantiate("a", false, false).unwrap();
    let b = again.instantiate("b", false, false).unwrap();
    assert_eq!(first.live_instances(), 2);
    drop((a, b));
    // A file rewritten in place (a repack: another length) is a new version: opened again,
    // replacing the old one in the pool.
    let mut entries = fmu_entries(Variant::SMALL);
    entries.push(Entry::File(
        "documentation/notes.txt".into(),
        b"repacked".to_vec(),
    ));
    write_zip(&path, &entries);
    let repacked = pool.open(&path).unwrap();
    assert!(
        !Arc::ptr_eq(&first, &repacked),
        "a rewritten file was not reopened"
    );
    assert_eq!(pool.len(), 1);
    // An instance outlives the pool and its Fmu: it holds its library and folder.
    let c = repacked.instantiate("c", false, false).unwrap();
    let folder = repacked.unpacked_dir().to_owned();
    drop((pool, first, again, repacked));
    assert!(folder.is_dir());
    drop(c);
    assert!(!folder.exists(), "the unpack folder outlived every holder");
}

#[test]
fn an_fmu_instantiable_once_per_process_is_never_shared() {
    let xml = model_description(Variant::SMALL, "2.0").replace(
        "canBeInstantiatedOnlyOncePerProcess=\"false\"",
        "canBeInstantiatedOnlyOncePerProcess=\"true\"",
    );
    let entries: Vec<Entry> = fmu_entries(Variant::SMALL)
        .into_iter()
        .map(|e| match e {
            Entry::File(name, _) if name == "modelDescription.xml" => {
                Entry::File(name, xml.clone().into_bytes())
            }
            other => other,
        })
        .collect();
    let path = scratch_dir().join("pooled-once.fmu");
    write_zip(&path, &entries);
    let pool = FmuPool::new();
    let first = pool.open(&path).unwrap();
    let second = pool.open(&path).unwrap();
    assert!(!Arc::ptr_eq(&first, &second));
    assert!(pool.is_empty());
    // Each is its own loaded copy, so both may have an instance at once.
    let _a = first.instantiate("a", false, false).unwrap();
    let _b = second.instantiate("b", false, false).unwrap();
}

#[test]
fn a_missing_file_is_an_error_naming_it() {
    let pool = FmuPool::new();
    let missing = scratch_dir().join("no-such.fmu");
    let error = pool.open(&missing).unwrap_err().to_string();
    assert!(error.contains("no-such.fmu"), "{error}");
}
