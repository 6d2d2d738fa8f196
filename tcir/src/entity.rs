//! Side tables keyed by the IR's entities.
//!
//! An analysis attaches its results to a program without touching it: a
//! [`SecondaryMap<Value, Range>`] holds one range per value, indexed by the value itself,
//! so no caller converts an id into a bare index.

use crate::ir::{InputId, ParamId, Value};
use std::fmt;
use std::marker::PhantomData;
use std::ops::{Index, IndexMut};

/// An IR entity that numbers its kind densely from zero: a key of a [`SecondaryMap`].
pub trait EntityRef: Copy + Eq {
    fn new(index: usize) -> Self;
    fn index(self) -> usize;
}

impl EntityRef for Value {
    fn new(index: usize) -> Value {
        Value(index as u32)
    }
    fn index(self) -> usize {
        self.0 as usize
    }
}

impl EntityRef for ParamId {
    fn new(index: usize) -> ParamId {
        ParamId(index as u32)
    }
    fn index(self) -> usize {
        self.0 as usize
    }
}

impl EntityRef for InputId {
    fn new(index: usize) -> InputId {
        InputId(index as u32)
    }
    fn index(self) -> usize {
        self.0 as usize
    }
}

/// A table of one `V` per entity `K`. Reading a key past the end gives the default value,
/// writing one grows the table, so a map built for part of a program can be read for all
/// of it.
#[derive(Clone, PartialEq, Eq, Hash)]
pub struct SecondaryMap<K: EntityRef, V: Clone> {
    elems: Vec<V>,
    default: V,
    key: PhantomData<K>,
}

impl<K: EntityRef, V: Clone + Default> Default for SecondaryMap<K, V> {
    fn default() -> Self {
        SecondaryMap::with_default(V::default())
    }
}

impl<K: EntityRef, V: Clone> SecondaryMap<K, V> {
    /// An empty map whose every key reads as `default`.
    pub fn with_default(default: V) -> Self {
        SecondaryMap { elems: Vec::new(), default, key: PhantomData }
    }

    /// A map of the values `elems` gives keys 0, 1, 2, …, in order.
    pub fn from_vec(elems: Vec<V>, default: V) -> Self {
        SecondaryMap { elems, default, key: PhantomData }
    }

    /// How many keys have been written (or filled) so far.
    pub fn len(&self) -> usize {
        self.elems.len()
    }

    pub fn is_empty(&self) -> bool {
        self.elems.is_empty()
    }

    /// The value of `k`, or the default past the end.
    pub fn get(&self, k: K) -> &V {
        self.elems.get(k.index()).unwrap_or(&self.default)
    }

    /// Appends the value of the next key.
    pub fn push(&mut self, v: V) -> K {
        self.elems.push(v);
        K::new(self.elems.len() - 1)
    }

    /// The values in key order, as far as written.
    pub fn values(&self) -> std::slice::Iter<'_, V> {
        self.elems.iter()
    }

    /// The keys written so far with their values.
    pub fn iter(&self) -> impl Iterator<Item = (K, &V)> + '_ {
        self.elems.iter().enumerate().map(|(i, v)| (K::new(i), v))
    }

    /// The values as a slice in key order (the first [`SecondaryMap::len`] keys).
    pub fn as_slice(&self) -> &[V] {
        &self.elems
    }
}

impl<K: EntityRef, V: Clone> Index<K> for SecondaryMap<K, V> {
    type Output = V;
    fn index(&self, k: K) -> &V {
        self.get(k)
    }
}

impl<K: EntityRef, V: Clone> IndexMut<K> for SecondaryMap<K, V> {
    fn index_mut(&mut self, k: K) -> &mut V {
        let i = k.index();
        if i >= self.elems.len() {
            self.elems.resize(i + 1, self.default.clone());
        }
        &mut self.elems[i]
    }
}

impl<K: EntityRef, V: Clone + fmt::Debug> fmt::Debug for SecondaryMap<K, V> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.elems.iter()).finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_default_past_the_end_and_grows_on_write() {
        let mut m: SecondaryMap<Value, u32> = SecondaryMap::default();
        assert_eq!(m[Value(3)], 0);
        m[Value(2)] = 7;
        assert_eq!(m.len(), 3);
        assert_eq!(m.as_slice(), &[0, 0, 7]);
        assert_eq!(m.push(9), Value(3));
        assert_eq!(m.iter().map(|(k, &v)| (k.0, v)).collect::<Vec<_>>(), [(0, 0), (1, 0), (2, 7), (3, 9)]);
    }
}
