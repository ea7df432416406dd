//! [`Memo`]: a value computed on first use and shared by the clones of its owner, which is no
//! part of the owner's value (it compares equal always and is not saved).

use std::sync::{Arc, OnceLock};

/// A lazily computed, shared value kept beside a model (see the module documentation).
pub(crate) struct Memo<T: ?Sized>(OnceLock<Arc<T>>);

impl<T: ?Sized> Memo<T> {
    /// The value, computed by `init` on the first call.
    pub(crate) fn get_or_init(&self, init: impl FnOnce() -> Arc<T>) -> &T {
        self.0.get_or_init(init)
    }
}

impl<T: ?Sized> Default for Memo<T> {
    fn default() -> Self {
        Memo(OnceLock::new())
    }
}

impl<T: ?Sized> Clone for Memo<T> {
    /// The clone shares the computed value (or computes its own later).
    fn clone(&self) -> Self {
        Memo(self.0.clone())
    }
}

impl<T: ?Sized> PartialEq for Memo<T> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl<T: ?Sized> std::fmt::Debug for Memo<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Memo").field(&self.0.get().is_some()).finish()
    }
}
