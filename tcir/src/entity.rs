//! Entities and the tables keyed by them, as Cranelift's `cranelift-entity` has them.
//!
//! An entity is a dense number naming one thing of a kind: a value, an input, a
//! parameter, a backend's register. It is defined with [`entity_impl!`], which writes its
//! [`EntityRef`] beside it, and it is never turned into a bare index by hand: the things
//! it names live in a [`PrimaryMap`] (which hands out the keys), and what an analysis
//! attaches to them in a [`SecondaryMap`] beside it.

use std::fmt;
use std::marker::PhantomData;
use std::ops::{Index, IndexMut};

/// An entity that numbers its kind densely from zero: the key of a [`PrimaryMap`] or a
/// [`SecondaryMap`].
pub trait EntityRef: Copy + Eq {
    /// The entity numbered `index`.
    fn new(index: usize) -> Self;
    /// Its number.
    fn index(self) -> usize;
}

/// Defines `$entity` (a tuple struct of one private `u32`) as an entity: its
/// [`EntityRef`], `from_u32`/`as_u32`, and, given a prefix, a `Display` that prints it
/// with that prefix (`v3`).
#[macro_export]
macro_rules! entity_impl {
    ($entity:ident) => {
        impl $crate::entity::EntityRef for $entity {
            #[inline]
            fn new(index: usize) -> Self {
                debug_assert!(index < u32::MAX as usize);
                $entity(index as u32)
            }
            #[inline]
            fn index(self) -> usize {
                self.0 as usize
            }
        }

        impl $entity {
            /// The entity numbered `n`.
            #[inline]
            pub const fn from_u32(n: u32) -> Self {
                $entity(n)
            }
            /// Its number.
            #[inline]
            pub const fn as_u32(self) -> u32 {
                self.0
            }
        }
    };
    ($entity:ident, $prefix:expr) => {
        $crate::entity_impl!($entity);

        impl ::std::fmt::Display for $entity {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                write!(f, concat!($prefix, "{}"), self.0)
            }
        }
    };
}

/// The keys `0..n` of an entity, in order.
pub fn keys<K: EntityRef>(n: usize) -> impl DoubleEndedIterator<Item = K> + ExactSizeIterator + Clone {
    (0..n).map(K::new)
}

/// The keys from `start` up to, not including, `end`.
pub fn range<K: EntityRef>(
    start: K,
    end: K,
) -> impl DoubleEndedIterator<Item = K> + ExactSizeIterator + Clone {
    (start.index()..end.index()).map(K::new)
}

/// The table that owns the things of one kind and numbers them: [`PrimaryMap::push`] gives
/// the key of what it appends.
#[derive(Clone, PartialEq, Eq, Hash)]
pub struct PrimaryMap<K: EntityRef, V> {
    elems: Vec<V>,
    key: PhantomData<K>,
}

impl<K: EntityRef, V> Default for PrimaryMap<K, V> {
    fn default() -> Self {
        PrimaryMap::new()
    }
}

impl<K: EntityRef, V> PrimaryMap<K, V> {
    pub fn new() -> Self {
        PrimaryMap { elems: Vec::new(), key: PhantomData }
    }

    pub fn with_capacity(n: usize) -> Self {
        PrimaryMap { elems: Vec::with_capacity(n), key: PhantomData }
    }

    /// Appends `v` and returns its key.
    pub fn push(&mut self, v: V) -> K {
        let k = self.next_key();
        self.elems.push(v);
        k
    }

    /// The key the next [`PrimaryMap::push`] returns.
    pub fn next_key(&self) -> K {
        K::new(self.elems.len())
    }

    pub fn len(&self) -> usize {
        self.elems.len()
    }

    pub fn is_empty(&self) -> bool {
        self.elems.is_empty()
    }

    /// Whether `k` names an entry.
    pub fn is_valid(&self, k: K) -> bool {
        k.index() < self.elems.len()
    }

    pub fn get(&self, k: K) -> Option<&V> {
        self.elems.get(k.index())
    }

    pub fn get_mut(&mut self, k: K) -> Option<&mut V> {
        self.elems.get_mut(k.index())
    }

    /// The last entry and its key.
    pub fn last(&self) -> Option<(K, &V)> {
        self.elems.last().map(|v| (K::new(self.elems.len() - 1), v))
    }

    /// The keys, in order.
    pub fn keys(&self) -> impl DoubleEndedIterator<Item = K> + ExactSizeIterator + Clone {
        keys(self.elems.len())
    }

    /// The entries, in key order.
    pub fn values(&self) -> std::slice::Iter<'_, V> {
        self.elems.iter()
    }

    pub fn values_mut(&mut self) -> std::slice::IterMut<'_, V> {
        self.elems.iter_mut()
    }

    /// The keys with their entries, in order.
    pub fn iter(&self) -> impl DoubleEndedIterator<Item = (K, &V)> + ExactSizeIterator + Clone {
        self.elems.iter().enumerate().map(|(i, v)| (K::new(i), v))
    }

    pub fn iter_mut(&mut self) -> impl DoubleEndedIterator<Item = (K, &mut V)> + ExactSizeIterator {
        self.elems.iter_mut().enumerate().map(|(i, v)| (K::new(i), v))
    }

    /// Removes every entry.
    pub fn clear(&mut self) {
        self.elems.clear();
    }

    /// Keeps the entries whose keys are below `k`.
    pub fn truncate(&mut self, k: K) {
        self.elems.truncate(k.index());
    }

    /// The entries as a slice in key order, for code that hands them on whole.
    pub fn as_slice(&self) -> &[V] {
        &self.elems
    }

    /// The entries' vector, in key order.
    pub fn into_vec(self) -> Vec<V> {
        self.elems
    }
}

impl<K: EntityRef, V> FromIterator<V> for PrimaryMap<K, V> {
    fn from_iter<I: IntoIterator<Item = V>>(iter: I) -> Self {
        PrimaryMap { elems: iter.into_iter().collect(), key: PhantomData }
    }
}

impl<K: EntityRef, V> From<Vec<V>> for PrimaryMap<K, V> {
    fn from(elems: Vec<V>) -> Self {
        PrimaryMap { elems, key: PhantomData }
    }
}

impl<K: EntityRef, V> Extend<V> for PrimaryMap<K, V> {
    fn extend<I: IntoIterator<Item = V>>(&mut self, iter: I) {
        self.elems.extend(iter)
    }
}

impl<K: EntityRef, V> Index<K> for PrimaryMap<K, V> {
    type Output = V;
    #[inline]
    fn index(&self, k: K) -> &V {
        &self.elems[k.index()]
    }
}

impl<K: EntityRef, V> IndexMut<K> for PrimaryMap<K, V> {
    #[inline]
    fn index_mut(&mut self, k: K) -> &mut V {
        &mut self.elems[k.index()]
    }
}

impl<K: EntityRef, V> IntoIterator for PrimaryMap<K, V> {
    type Item = (K, V);
    type IntoIter = std::iter::Map<std::iter::Enumerate<std::vec::IntoIter<V>>, fn((usize, V)) -> (K, V)>;
    /// The keys with their entries, in order.
    fn into_iter(self) -> Self::IntoIter {
        self.elems.into_iter().enumerate().map(|(i, v)| (K::new(i), v))
    }
}

impl<K: EntityRef, V: fmt::Debug> fmt::Debug for PrimaryMap<K, V> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.elems.iter()).finish()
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
    use crate::ir::Value;

    #[test]
    fn reads_default_past_the_end_and_grows_on_write() {
        let mut m: SecondaryMap<Value, u32> = SecondaryMap::default();
        assert_eq!(m[Value::from_u32(3)], 0);
        m[Value::from_u32(2)] = 7;
        assert_eq!(m.len(), 3);
        assert_eq!(m.as_slice(), &[0, 0, 7]);
        assert_eq!(m.push(9), Value::from_u32(3));
        assert_eq!(
            m.iter().map(|(k, &v)| (k.as_u32(), v)).collect::<Vec<_>>(),
            [(0, 0), (1, 0), (2, 7), (3, 9)]
        );
    }
}
