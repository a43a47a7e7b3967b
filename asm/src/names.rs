//! Name lookup without per-lookup allocation: the microword's field and value names
//! (case-insensitive, built from `isa::microword::FIELDS` at start-up) and the symbol interner
//! (case-sensitive; a local label is keyed by its scope's id and its own name, so `.done` in
//! scope `loop` costs no string building).
//!
//! For the fast path, a name of up to 8 bytes is packed into a `u64` ([`pack_folded_in`]) and
//! found with one probe of a perfect hash (a multiplier found at start-up gives every field
//! name, and every value name of a field, a slot of its own), and a field with few codes is
//! set from a table of the bits each code changes, made through `Microword::with` once
//! ([`FieldNames::set`]): no field position is known here.

use isa::microword::{FIELDS, Microword, Values};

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

/// Whether a byte may stand in an identifier (`[A-Za-z0-9_]`).
#[inline]
fn is_ident_byte(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

/// The case fold of [`pack_folded`]: bit 5 set in every byte. On identifier bytes it maps
/// `A`..`Z` to `a`..`z`, keeps `a`..`z` and digits, and maps `_` to 0x7F, so it is one-to-one
/// up to case, and no folded byte is zero.
const FOLD: u64 = 0x2020_2020_2020_2020;

/// A name of up to 8 identifier bytes packed little-endian into a `u64`, case-folded
/// ([`FOLD`]); bytes past the name stay zero, so packed names are equal exactly when the
/// names are equal but for case. `None` for a longer name or one with other bytes.
pub(crate) fn pack_folded(bytes: &[u8]) -> Option<u64> {
    if bytes.is_empty() || !bytes.iter().all(|&b| is_ident_byte(b)) {
        return None;
    }
    pack_folded_in(bytes, 0, bytes.len())
}

/// Per name length up to 8: the bytes of a packed name that hold it.
const KEEP: [u64; 9] = [
    0,
    0xff,
    0xffff,
    0xff_ffff,
    0xffff_ffff,
    0xff_ffff_ffff,
    0xffff_ffff_ffff,
    0xff_ffff_ffff_ffff,
    u64::MAX,
];

/// [`pack_folded`] of `text[start..end]`, which the lexer has found to be an identifier (not
/// checked again): eight bytes read at once, the name's bytes kept and folded.
#[inline(always)]
pub(crate) fn pack_folded_in(text: &[u8], start: usize, end: usize) -> Option<u64> {
    // (`end < start` wraps to a large length.)
    let len = end.wrapping_sub(start);
    if len > 8 {
        return None;
    }
    let raw = match text.get(start..start + 8) {
        Some(eight) => u64::from_le_bytes(eight.try_into().ok()?),
        None => {
            let mut tail = [0u8; 8];
            tail[..len].copy_from_slice(text.get(start..end)?);
            u64::from_le_bytes(tail)
        }
    };
    Some((raw | FOLD) & KEEP[len])
}

/// A perfect hash over a set of packed names ([`pack_folded`]): `(key * mul) >> shift` gives
/// every key of the set a slot of its own, which holds the key and its index in the set (so a
/// lookup is one multiplication and one load, with no probing). Found once, when the field
/// table's lookup is built, by trying multipliers from a fixed sequence.
#[derive(Clone, Debug)]
struct PerfectIndex {
    mul: u64,
    shift: u32,
    /// Per slot: a key (0: none; no packed name is 0) and its index.
    slots: Vec<(u64, u32)>,
}

impl PerfectIndex {
    /// The index for `keys` (0: a name that cannot be packed, left out; of keys equal to each
    /// other the first is kept), or `None` if no multiplier is found for them.
    fn build(keys: &[u64]) -> Option<PerfectIndex> {
        if keys.len() > u32::MAX as usize {
            return None;
        }
        let mut seed = 0x243f_6a88_85a3_08d3u64;
        let smallest = (keys.len().max(1) * 2).next_power_of_two().trailing_zeros();
        for bits in smallest..smallest + 6 {
            for _ in 0..512 {
                // splitmix64: the candidate multipliers, the same every run.
                seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
                let mut z = seed;
                z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
                let index = PerfectIndex {
                    mul: (z ^ (z >> 31)) | 1,
                    shift: 64 - bits,
                    slots: vec![(0, 0); 1 << bits],
                };
                if let Some(index) = index.fill(keys) {
                    return Some(index);
                }
            }
        }
        None
    }

    /// Places every key, or `None` on the first two keys that share a slot.
    fn fill(mut self, keys: &[u64]) -> Option<PerfectIndex> {
        for (i, &key) in keys.iter().enumerate() {
            if key == 0 {
                continue;
            }
            let slot = self.slot(key);
            match self.slots[slot] {
                (0, _) => self.slots[slot] = (key, i as u32),
                (other, _) if other == key => {}
                _ => return None,
            }
        }
        Some(self)
    }

    #[inline(always)]
    fn slot(&self, key: u64) -> usize {
        (key.wrapping_mul(self.mul) >> self.shift) as usize
    }

    /// The index of `key` if it is one of the keys it was built for (`key` is not 0).
    #[inline(always)]
    fn find(&self, key: u64) -> Option<usize> {
        let (k, i) = self.slots[self.slot(key)];
        (k == key).then_some(i as usize)
    }
}

/// A set of packed names and its perfect index. Not `complete` when a name cannot be packed
/// or no multiplier was found: the index then finds nothing, and lookups take the general
/// way.
#[derive(Clone, Debug)]
struct PackedNames {
    index: PerfectIndex,
    complete: bool,
}

impl PackedNames {
    fn new<'n>(names: impl Iterator<Item = &'n str>) -> PackedNames {
        let keys: Vec<u64> = names
            .map(|n| pack_folded(n.as_bytes()).unwrap_or(0))
            .collect();
        // A name that cannot be packed could still match a token only the general way.
        let index = if keys.contains(&0) {
            None
        } else {
            PerfectIndex::build(&keys)
        };
        let complete = index.is_some();
        PackedNames {
            index: index.unwrap_or(PerfectIndex {
                mul: 0,
                shift: 63,
                slots: vec![(0, 0); 2],
            }),
            complete,
        }
    }

    /// The index of the name packed as `key`; `Err(())` when the general lookup must answer.
    #[inline(always)]
    fn find(&self, key: u64) -> Result<Option<usize>, ()> {
        match self.index.find(key) {
            None if !self.complete => Err(()),
            found => Ok(found),
        }
    }
}

/// The field table's names: field name -> row, (row, value name) -> code, each also from a
/// perfect hash of names of up to 8 bytes packed; and the change tables that set codes.
#[derive(Clone, Debug)]
pub(crate) struct FieldNames {
    fields: Index,
    values: Index,
    value_entries: Vec<(u32, u32)>,
    /// The field names packed, by row.
    packed_fields: PackedNames,
    /// Per row: its value names packed, by code (none for a numeric field).
    packed_values: Vec<PackedNames>,
    /// Per row: where its codes start in `changes`, and how many it has there (0: none, the
    /// field has too many codes for a table).
    change_rows: Vec<(u32, u32)>,
    /// Per code of a field with at most [`MAX_TABLE_CODES`] codes: the bits that setting it
    /// flips in the all-defaults word ([`FieldNames::set`]).
    changes: Vec<u128>,
}

/// The most codes a field may have for [`FieldNames::set`] to take them from a table.
const MAX_TABLE_CODES: u64 = 256;

impl FieldNames {
    /// Builds the lookup from `FIELDS` as it is now.
    pub(crate) fn new() -> FieldNames {
        let mut fields = Index::with_capacity(FIELDS.len());
        let mut values = Index::with_capacity(FIELDS.len() * 8);
        let mut value_entries = Vec::new();
        let packed_fields = PackedNames::new(FIELDS.iter().map(|f| f.name));
        let packed_values = FIELDS
            .iter()
            .map(|f| match f.values {
                Values::Names(names) => PackedNames::new(names.iter().copied()),
                Values::Unsigned | Values::Integer => PackedNames::new(std::iter::empty()),
            })
            .collect();
        let default = Microword::default_word();
        let mut change_rows = Vec::with_capacity(FIELDS.len());
        let mut changes = Vec::new();
        for (row, f) in FIELDS.iter().enumerate() {
            let codes = match f.values {
                Values::Names(names) => names.len() as u64,
                Values::Unsigned | Values::Integer => f.value_mask().saturating_add(1),
            };
            // (A field whose codes the table does not all take gets no table: `set` then
            // asks `Microword::with` each time.)
            let table: Option<Vec<u128>> = (codes <= MAX_TABLE_CODES)
                .then(|| {
                    (0..codes)
                        .map(|code| default.with(f.id, code).ok().map(|set| set.0 ^ default.0))
                        .collect()
                })
                .flatten();
            match table {
                Some(table) => {
                    change_rows.push((changes.len() as u32, codes as u32));
                    changes.extend(table);
                }
                None => change_rows.push((0, 0)),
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
                }
            }
        }
        FieldNames {
            fields,
            values,
            value_entries,
            packed_fields,
            packed_values,
            change_rows,
            changes,
        }
    }

    /// `word` with the code `code` set in the field of row `row`, for a word that still holds
    /// that field's default: the same word as [`Microword::with`] gives (`None` where it
    /// fails). A field with few codes takes them from a table made through
    /// [`Microword::with`] once: setting a field changes only its own bits, so the bits that
    /// setting a code flips in the all-defaults word are the bits it flips in any word whose
    /// field is at its default.
    #[inline]
    pub(crate) fn set(&self, word: Microword, row: usize, code: u64) -> Option<Microword> {
        let (base, codes) = self.change_rows[row];
        if code < u64::from(codes) {
            Some(Microword(
                word.0 ^ self.changes[base as usize + code as usize],
            ))
        } else if codes == 0 {
            word.with(FIELDS[row].id, code).ok()
        } else {
            None
        }
    }

    /// The row of a field name (case-insensitive), given also packed ([`pack_folded`]) when
    /// it is short: then found with one probe of a perfect hash.
    #[inline(always)]
    pub(crate) fn field_in(&self, packed: Option<u64>, name: &[u8]) -> Option<usize> {
        match packed.map(|p| self.packed_fields.find(p)) {
            Some(Ok(found)) => found,
            _ => self.field(name),
        }
    }

    /// The code of a value name of the field in row `row` (case-insensitive), given also
    /// packed when it is short: then found with one probe of a perfect hash.
    #[inline(always)]
    pub(crate) fn value_in(&self, row: usize, packed: Option<u64>, name: &[u8]) -> Option<u64> {
        match packed.map(|p| self.packed_values[row].find(p)) {
            Some(Ok(found)) => found.map(|code| code as u64),
            _ => self.value(row, name),
        }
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
            Some(s) => {
                let (global, local) = (self.name(s), self.name(id));
                let mut full = String::with_capacity(global.len() + 1 + local.len());
                full.push_str(global);
                full.push('.');
                full.push_str(local);
                full
            }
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
        // The table's names all pack, so every packed lookup takes its perfect hash.
        assert!(names.packed_fields.complete);
        for (row, f) in FIELDS.iter().enumerate() {
            let upper = f.name.to_ascii_uppercase();
            let p = pack_folded(upper.as_bytes());
            assert_eq!(names.packed_fields.find(p.unwrap()), Ok(Some(row)));
            assert_eq!(names.field_in(p, upper.as_bytes()), Some(row));
            assert!(names.packed_values[row].complete);
            if let Values::Names(vals) = f.values {
                for (code, v) in vals.iter().enumerate() {
                    let pv = pack_folded(v.as_bytes());
                    assert_eq!(names.value_in(row, pv, v.as_bytes()), Some(code as u64));
                }
            }
            // Names of other fields, and other values, are not found.
            for other in FIELDS.iter().filter(|o| o.id != f.id) {
                let po = pack_folded(other.name.as_bytes());
                assert_ne!(names.field_in(po, other.name.as_bytes()), Some(row));
                if let Values::Names(vals) = other.values {
                    for v in vals.iter().filter(|v| f.code_of(v).is_none()) {
                        let pv = pack_folded(v.as_bytes());
                        assert_eq!(names.value_in(row, pv, v.as_bytes()), None);
                    }
                }
            }
        }
        for absent in ["alu_", "x", "nosuch", "zz9", "alux", "_"] {
            let p = pack_folded(absent.as_bytes());
            assert_eq!(names.field_in(p, absent.as_bytes()), None, "{absent}");
        }
    }

    #[test]
    fn perfect_indexes_place_every_key_apart_and_keep_the_first_of_equal_keys() {
        let keys: Vec<u64> = (1..=300u64).map(|k| k * 0x0101_0101).collect();
        let ix = PerfectIndex::build(&keys).expect("a multiplier for 300 keys");
        for (i, &k) in keys.iter().enumerate() {
            assert_eq!(ix.find(k), Some(i));
        }
        assert_eq!(ix.find(7), None);
        let keys = [5, 9, 5, 0];
        let ix = PerfectIndex::build(&keys).unwrap();
        assert_eq!(ix.find(5), Some(0));
        assert_eq!(ix.find(9), Some(1));
    }

    #[test]
    fn codes_set_as_the_table_sets_them() {
        let names = FieldNames::new();
        let default = Microword::default_word();
        // Every code (the first 300 of a wide field) and one past the last, alone and on a
        // word with every other field already changed.
        for (row, f) in FIELDS.iter().enumerate() {
            let mut others = default;
            for g in FIELDS.iter().filter(|g| g.id != f.id) {
                others = others.with(g.id, u64::from(g.default == 0)).unwrap();
            }
            let codes = match f.values {
                Values::Names(vals) => vals.len() as u64,
                _ => f.value_mask().saturating_add(1).min(300),
            };
            for code in (0..codes).chain([codes, f.value_mask().saturating_add(1)]) {
                for word in [default, others] {
                    assert_eq!(
                        names.set(word, row, code),
                        word.with(f.id, code).ok(),
                        "{} = {code}",
                        f.name
                    );
                }
            }
        }
    }

    #[test]
    fn names_pack_the_same_read_at_once_or_byte_by_byte() {
        let text = b"alu=ADD a_b9=x ZZZZZZZZ yyyyyyyyy q";
        for (s, e) in [
            (0, 3),
            (4, 7),
            (8, 12),
            (13, 14),
            (15, 23),
            (24, 33),
            (34, 35),
        ] {
            let folded: Vec<u8> = text[s..e].to_ascii_lowercase();
            let by_byte = (e - s <= 8).then(|| {
                folded
                    .iter()
                    .enumerate()
                    .map(|(k, &b)| u64::from(b | 0x20) << (8 * k))
                    .sum::<u64>()
            });
            assert_eq!(pack_folded_in(text, s, e), by_byte, "{s}..{e}");
            assert_eq!(pack_folded(&text[s..e]), by_byte);
        }
        assert_eq!(pack_folded(b"alu"), pack_folded(b"ALU"));
        assert_ne!(pack_folded(b"a_"), pack_folded(b"a"));
        assert_eq!(pack_folded(b"a-b"), None);
        assert_eq!(pack_folded(b""), None);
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
