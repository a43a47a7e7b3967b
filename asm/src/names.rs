//! Name lookup without per-lookup allocation: the microword's field and value names
//! (case-insensitive, built from `isa::microword::FIELDS` at start-up) and the symbol interner
//! (case-sensitive; a local label is keyed by its scope's id and its own name, so `.done` in
//! scope `loop` costs no string building).

use isa::microword::{FIELDS, Values};

const EMPTY: u32 = u32::MAX;

/// A name as a lookup key. A name of up to 8 bytes is packed into `word` exactly
/// (ASCII-lowercased for case-insensitive tables), so comparing keys compares names; a longer
/// name keeps a hash there and its bytes are compared on a match.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Key {
    word: u64,
    len: u32,
    tag: u32,
}

impl Key {
    #[inline]
    fn new(tag: u32, bytes: &[u8], fold_case: bool) -> Key {
        let fold = |b: u8| if fold_case { b.to_ascii_lowercase() } else { b };
        let word = if bytes.len() <= 8 {
            let mut v = 0u64;
            for (k, &b) in bytes.iter().enumerate() {
                v |= u64::from(fold(b)) << (8 * k);
            }
            v
        } else {
            bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
                (h ^ u64::from(fold(b))).wrapping_mul(0x0000_0100_0000_01b3)
            })
        };
        Key {
            word,
            len: bytes.len() as u32,
            tag,
        }
    }

    /// Whether equal keys mean equal names (otherwise the bytes decide).
    #[inline]
    fn exact(self) -> bool {
        self.len <= 8
    }

    #[inline]
    fn hash(self) -> u64 {
        (self.word ^ (u64::from(self.tag) << 40) ^ u64::from(self.len).rotate_right(8))
            .wrapping_mul(0x9e37_79b9_7f4a_7c15)
    }
}

/// An open-addressing table from keys to entry numbers; the owner compares long names.
#[derive(Clone, Debug)]
struct Index {
    slots: Vec<(Key, u32)>,
    used: usize,
}

const NO_KEY: Key = Key {
    word: 0,
    len: 0,
    tag: 0,
};

impl Index {
    fn with_capacity(n: usize) -> Index {
        let size = (n * 2).next_power_of_two().max(16);
        Index {
            slots: vec![(NO_KEY, EMPTY); size],
            used: 0,
        }
    }

    #[inline]
    fn slot(&self, key: Key) -> usize {
        // Fibonacci hashing: the high bits of the product pick the slot.
        (key.hash() >> (64 - self.slots.len().trailing_zeros())) as usize
    }

    #[inline]
    fn find(&self, key: Key, mut is_name: impl FnMut(u32) -> bool) -> Option<u32> {
        let mask = self.slots.len() - 1;
        let mut i = self.slot(key);
        loop {
            let (k, e) = self.slots[i];
            if e == EMPTY {
                return None;
            }
            if k == key && (key.exact() || is_name(e)) {
                return Some(e);
            }
            i = (i + 1) & mask;
        }
    }

    fn insert(&mut self, key: Key, entry: u32) {
        if (self.used + 1) * 2 > self.slots.len() {
            let bigger = vec![(NO_KEY, EMPTY); self.slots.len() * 2];
            let old = std::mem::replace(&mut self.slots, bigger);
            self.used = 0;
            for (k, e) in old {
                if e != EMPTY {
                    self.put(k, e);
                }
            }
        }
        self.put(key, entry);
    }

    fn put(&mut self, key: Key, entry: u32) {
        let mask = self.slots.len() - 1;
        let mut i = self.slot(key);
        while self.slots[i].1 != EMPTY {
            i = (i + 1) & mask;
        }
        self.slots[i] = (key, entry);
        self.used += 1;
    }
}

/// A name of up to 8 bytes packed little-endian into a `u64`, ASCII-lowercased. Identifiers
/// hold no NUL byte, so packed names are equal exactly when the names are equal but for case.
#[inline]
pub(crate) fn pack_folded(bytes: &[u8]) -> Option<u64> {
    if bytes.len() > 8 {
        return None;
    }
    let mut v = 0u64;
    for (k, &b) in bytes.iter().enumerate() {
        v |= u64::from(b.to_ascii_lowercase()) << (8 * k);
    }
    Some(v)
}

/// A small open-addressing map from two packed names to two numbers.
#[derive(Clone, Debug)]
struct PackedMap {
    slots: Vec<(u64, u64, u32, u32)>,
    shift: u32,
}

impl PackedMap {
    fn new(entries: usize) -> PackedMap {
        let size = (entries * 4).next_power_of_two().max(16);
        PackedMap {
            slots: vec![(0, 0, EMPTY, 0); size],
            shift: 64 - size.trailing_zeros(),
        }
    }

    #[inline]
    fn slot(&self, a: u64, b: u64) -> usize {
        ((a.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ b).wrapping_mul(0xff51_afd7_ed55_8ccd)
            >> self.shift) as usize
    }

    fn insert(&mut self, a: u64, b: u64, x: u32, y: u32) {
        if self.get(a, b).is_some() {
            return;
        }
        let mask = self.slots.len() - 1;
        let mut i = self.slot(a, b);
        while self.slots[i].2 != EMPTY {
            i = (i + 1) & mask;
        }
        self.slots[i] = (a, b, x, y);
    }

    #[inline]
    fn get(&self, a: u64, b: u64) -> Option<(u32, u32)> {
        let mask = self.slots.len() - 1;
        let mut i = self.slot(a, b);
        loop {
            let (sa, sb, x, y) = self.slots[i];
            if x == EMPTY {
                return None;
            }
            if sa == a && sb == b {
                return Some((x, y));
            }
            i = (i + 1) & mask;
        }
    }
}

/// The field table's names: field name -> row, (row, value name) -> code; and, for names of
/// up to 8 bytes, packed maps that answer both in one probe.
#[derive(Clone, Debug)]
pub(crate) struct FieldNames {
    fields: Index,
    values: Index,
    value_entries: Vec<(u32, u32)>,
    /// Packed field name -> (row, 0).
    packed_fields: PackedMap,
    /// (packed field name, packed value name) -> (row, code).
    packed_pairs: PackedMap,
}

impl FieldNames {
    /// Builds the lookup from `FIELDS` as it is now.
    pub(crate) fn new() -> FieldNames {
        let mut fields = Index::with_capacity(FIELDS.len());
        let mut values = Index::with_capacity(FIELDS.len() * 8);
        let mut value_entries = Vec::new();
        let mut packed_fields = PackedMap::new(FIELDS.len());
        let pairs: usize = FIELDS
            .iter()
            .map(|f| {
                if let Values::Names(n) = f.values {
                    n.len()
                } else {
                    0
                }
            })
            .sum();
        let mut packed_pairs = PackedMap::new(pairs);
        for (row, f) in FIELDS.iter().enumerate() {
            let packed = pack_folded(f.name.as_bytes());
            if let Some(p) = packed {
                packed_fields.insert(p, 0, row as u32, 0);
            }
            let key = Key::new(0, f.name.as_bytes(), true);
            if fields
                .find(key, |e| {
                    FIELDS[e as usize].name.eq_ignore_ascii_case(f.name)
                })
                .is_none()
            {
                fields.insert(key, row as u32);
            }
            if let Values::Names(names) = f.values {
                for (code, n) in names.iter().enumerate() {
                    let key = Key::new(row as u32, n.as_bytes(), true);
                    let known = values.find(key, |e| {
                        let (r, c) = value_entries[e as usize];
                        r == row as u32 && names[c as usize].eq_ignore_ascii_case(n)
                    });
                    if known.is_none() {
                        values.insert(key, value_entries.len() as u32);
                        value_entries.push((row as u32, code as u32));
                    }
                    if let (Some(p), Some(v)) = (packed, pack_folded(n.as_bytes())) {
                        packed_pairs.insert(p, v, row as u32, code as u32);
                    }
                }
            }
        }
        FieldNames {
            fields,
            values,
            value_entries,
            packed_fields,
            packed_pairs,
        }
    }

    /// The row of a field name given packed ([`pack_folded`]).
    #[inline]
    pub(crate) fn field_packed(&self, name: u64) -> Option<usize> {
        self.packed_fields.get(name, 0).map(|(row, _)| row as usize)
    }

    /// The row and code of a named value, both names given packed ([`pack_folded`]); `None`
    /// when the field is not a named field or the value is not one of its names.
    #[inline]
    pub(crate) fn pair_packed(&self, field: u64, value: u64) -> Option<(usize, u64)> {
        self.packed_pairs
            .get(field, value)
            .map(|(row, code)| (row as usize, u64::from(code)))
    }

    /// The row in `FIELDS` of a field name (case-insensitive).
    #[inline]
    pub(crate) fn field(&self, name: &[u8]) -> Option<usize> {
        self.fields
            .find(Key::new(0, name, true), |e| {
                FIELDS[e as usize]
                    .name
                    .as_bytes()
                    .eq_ignore_ascii_case(name)
            })
            .map(|e| e as usize)
    }

    /// The code of a value name of the field in row `row` (case-insensitive).
    #[inline]
    pub(crate) fn value(&self, row: usize, name: &[u8]) -> Option<u64> {
        let Values::Names(names) = FIELDS[row].values else {
            return None;
        };
        self.values
            .find(Key::new(row as u32, name, true), |e| {
                let (r, c) = self.value_entries[e as usize];
                r == row as u32 && names[c as usize].as_bytes().eq_ignore_ascii_case(name)
            })
            .map(|e| u64::from(self.value_entries[e as usize].1))
    }
}

/// An interned symbol name: a global name, or a local name inside a global's scope.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) struct SymId(pub(crate) u32);

#[derive(Clone, Copy, Debug)]
struct SymEntry {
    scope: u32,
    start: u32,
    len: u32,
}

/// The symbol interner.
#[derive(Clone, Debug)]
pub(crate) struct Interner {
    index: Index,
    entries: Vec<SymEntry>,
    text: String,
}

impl Interner {
    pub(crate) fn new() -> Interner {
        Interner {
            index: Index::with_capacity(1024),
            entries: Vec::new(),
            text: String::new(),
        }
    }

    fn entry_is(&self, e: u32, scope: u32, name: &str) -> bool {
        let en = self.entries[e as usize];
        en.scope == scope && &self.text[en.start as usize..(en.start + en.len) as usize] == name
    }

    /// The id of `name` in `scope` (`None`: a global name), interning it if new.
    #[inline]
    pub(crate) fn intern(&mut self, scope: Option<SymId>, name: &str) -> SymId {
        let s = scope.map_or(EMPTY, |s| s.0);
        let key = Key::new(s, name.as_bytes(), false);
        if let Some(e) = self.index.find(key, |e| self.entry_is(e, s, name)) {
            return SymId(e);
        }
        let id = self.entries.len() as u32;
        self.entries.push(SymEntry {
            scope: s,
            start: self.text.len() as u32,
            len: name.len() as u32,
        });
        self.text.push_str(name);
        self.index.insert(key, id);
        SymId(id)
    }

    /// How many names.
    pub(crate) fn len(&self) -> usize {
        self.entries.len()
    }

    /// The name without its scope.
    pub(crate) fn name(&self, id: SymId) -> &str {
        let en = self.entries[id.0 as usize];
        &self.text[en.start as usize..(en.start + en.len) as usize]
    }

    /// The scope of a local name.
    pub(crate) fn scope(&self, id: SymId) -> Option<SymId> {
        let s = self.entries[id.0 as usize].scope;
        (s != EMPTY).then_some(SymId(s))
    }

    /// The full name: `name`, or `scope.name` for a local.
    pub(crate) fn full_name(&self, id: SymId) -> String {
        match self.scope(id) {
            Some(s) => format!("{}.{}", self.name(s), self.name(id)),
            None => self.name(id).to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_field_and_value_of_the_table_is_found_in_any_case() {
        let names = FieldNames::new();
        for (row, f) in FIELDS.iter().enumerate() {
            assert_eq!(names.field(f.name.as_bytes()), Some(row));
            assert_eq!(
                names.field(f.name.to_ascii_uppercase().as_bytes()),
                Some(row)
            );
            if let Values::Names(vals) = f.values {
                for (code, v) in vals.iter().enumerate() {
                    assert_eq!(
                        names.value(row, v.to_ascii_lowercase().as_bytes()),
                        Some(code as u64)
                    );
                }
                assert_eq!(names.value(row, b"no-such-value"), None);
            }
        }
        assert_eq!(names.field(b"nosuchfield"), None);
        for (row, f) in FIELDS.iter().enumerate() {
            let p = pack_folded(f.name.to_ascii_uppercase().as_bytes()).unwrap();
            assert_eq!(names.field_packed(p), Some(row));
            if let Values::Names(vals) = f.values {
                for (code, v) in vals.iter().enumerate() {
                    let pv = pack_folded(v.as_bytes()).unwrap();
                    assert_eq!(names.pair_packed(p, pv), Some((row, code as u64)));
                }
            }
        }
        assert_eq!(names.field(b"alu_"), None);
    }

    #[test]
    fn interner_separates_scopes_and_case() {
        let mut i = Interner::new();
        let g = i.intern(None, "loop");
        let l = i.intern(Some(g), "done");
        assert_ne!(i.intern(None, "done"), l);
        assert_ne!(i.intern(None, "Loop"), g);
        assert_eq!(i.intern(Some(g), "done"), l);
        assert_eq!(i.full_name(l), "loop.done");
        for n in 0..5000 {
            i.intern(None, &format!("l{n}"));
        }
        assert_eq!(i.intern(None, "l4321"), i.intern(None, "l4321"));
        assert_eq!(i.name(g), "loop");
    }
}
