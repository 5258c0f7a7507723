//! `forget_all` clears every memo of the process: in its own test process, so that it
//! cannot empty the memos of the unit tests running beside it.

use std::sync::Arc;
use vbww_memo::{forget_all, Memo};

#[test]
fn forget_all_empties_every_memo_and_frees_what_no_one_else_holds() {
    static FIRST: Memo<u8, Arc<Vec<u8>>> = Memo::new(4);
    static SECOND: Memo<u16, Arc<Vec<u8>>> = Memo::new(4);
    let held = FIRST
        .get_or_try_insert_with(1, || Ok::<_, ()>(Arc::new(vec![1; 1000])))
        .unwrap();
    let dropped = Arc::downgrade(
        &SECOND
            .get_or_try_insert_with(2, || Ok::<_, ()>(Arc::new(vec![2; 1000])))
            .unwrap(),
    );
    assert_eq!((FIRST.len(), SECOND.len()), (1, 1));
    forget_all();
    assert!(FIRST.is_empty() && SECOND.is_empty());
    assert_eq!(held.len(), 1000, "a value in use lives on");
    assert!(
        dropped.upgrade().is_none(),
        "a value no one holds was freed"
    );
    // Usable again afterwards.
    let again = FIRST.get_or_try_insert_with(3, || Ok::<_, ()>(Arc::new(Vec::new())));
    assert_eq!(again.map(|v| v.len()), Ok(0));
}
