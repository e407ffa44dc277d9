//! Snapshots of one env copy: a versioned, checksummed byte format that a
//! session can be rebuilt from, bit for bit.
//!
//! Layout (little-endian): the magic `PMTGSNAP`, the format version (u32),
//! the software version that wrote it (string), then the body (env id, the
//! session's resolved config, the copy's episode overrides, autoreset mode,
//! initial seed, random stream, flags, and the env's own state as one
//! length-prefixed block), then an FNV-1a 64-bit hash of everything before
//! it. The hash is also the snapshot's state hash: two copies in the same
//! state give the same hash.
//!
//! Reading never trusts the bytes: every length is checked against what is
//! left, a wrong magic, format, software version or hash is refused with a
//! message saying which, and an env refuses state that is not its own.

use crate::config::{Overrides, Value};
use crate::error::EnvError;

/// First bytes of every snapshot.
pub const MAGIC: &[u8; 8] = b"PMTGSNAP";
/// The snapshot format this build writes and reads.
pub const FORMAT: u32 = 1;
/// The software version written into snapshots; another version's are refused
/// (physics state layouts may differ between versions).
pub const SOFTWARE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// FNV-1a, 64 bits.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The error for a snapshot that cannot be read.
pub fn bad(reason: impl Into<String>) -> EnvError {
    EnvError::Snapshot { reason: reason.into() }
}

/// Appends values to a byte buffer.
#[derive(Debug, Default)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Writer {
    /// An empty buffer.
    pub fn new() -> Self {
        Self::default()
    }
    /// The bytes written.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
    /// A byte.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    /// A u32.
    pub fn u32(&mut self, v: u32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A u64.
    pub fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// An f64, bit for bit.
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    /// f64s with their count.
    pub fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        v.iter().for_each(|x| self.f64(*x));
    }
    /// f32s with their count, bit for bit.
    pub fn f32s(&mut self, v: &[f32]) {
        self.u64(v.len() as u64);
        v.iter().for_each(|x| self.u32(x.to_bits()));
    }
    /// Bytes with their length.
    pub fn bytes(&mut self, v: &[u8]) {
        self.u64(v.len() as u64);
        self.buf.extend_from_slice(v);
    }
    /// A string with its length.
    pub fn str(&mut self, v: &str) {
        self.bytes(v.as_bytes());
    }
    /// Config values by key.
    pub fn overrides(&mut self, o: &Overrides) {
        self.u64(o.len() as u64);
        for (k, v) in o {
            self.str(k);
            match v {
                Value::Flag(b) => {
                    self.u8(0);
                    self.u8(u8::from(*b));
                }
                Value::Integer(i) => {
                    self.u8(1);
                    self.u64(*i as u64);
                }
                Value::Number(x) => {
                    self.u8(2);
                    self.f64(*x);
                }
                Value::Text(t) => {
                    self.u8(3);
                    self.str(t);
                }
            }
        }
    }
}

/// Reads values back, refusing truncated or malformed input.
#[derive(Debug)]
pub struct Reader<'a> {
    buf: &'a [u8],
    what: &'static str,
}

impl<'a> Reader<'a> {
    /// Reads `buf`; `what` names the part in errors (e.g. "minitaur state").
    pub fn new(buf: &'a [u8], what: &'static str) -> Self {
        Self { buf, what }
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], EnvError> {
        if n > self.buf.len() {
            return Err(bad(format!("{}: truncated ({} bytes needed, {} left)", self.what, n, self.buf.len())));
        }
        let (head, rest) = self.buf.split_at(n);
        self.buf = rest;
        Ok(head)
    }
    /// A byte.
    pub fn u8(&mut self) -> Result<u8, EnvError> {
        Ok(self.take(1)?[0])
    }
    /// A flag byte (0 or 1).
    pub fn flag(&mut self) -> Result<bool, EnvError> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(bad(format!("{}: flag byte {b} is neither 0 nor 1", self.what))),
        }
    }
    /// A u32.
    pub fn u32(&mut self) -> Result<u32, EnvError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4 bytes")))
    }
    /// A u64.
    pub fn u64(&mut self) -> Result<u64, EnvError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    /// An f64.
    pub fn f64(&mut self) -> Result<f64, EnvError> {
        Ok(f64::from_bits(self.u64()?))
    }
    /// A count, bounded by what is left (each element at least `min_size` bytes).
    fn count(&mut self, min_size: usize) -> Result<usize, EnvError> {
        let n = self.u64()?;
        if n > (self.buf.len() / min_size.max(1)) as u64 {
            return Err(bad(format!("{}: a count of {n} exceeds the {} bytes left", self.what, self.buf.len())));
        }
        Ok(n as usize)
    }
    /// f64s with their count.
    pub fn f64s(&mut self) -> Result<Vec<f64>, EnvError> {
        let n = self.count(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    /// Exactly `n` f64s.
    pub fn f64s_exact(&mut self, n: usize, field: &str) -> Result<Vec<f64>, EnvError> {
        let v = self.f64s()?;
        if v.len() != n {
            return Err(bad(format!("{}: {field} has {} values, expected {n}", self.what, v.len())));
        }
        Ok(v)
    }
    /// f32s with their count.
    pub fn f32s(&mut self) -> Result<Vec<f32>, EnvError> {
        let n = self.count(4)?;
        (0..n).map(|_| self.u32().map(f32::from_bits)).collect()
    }
    /// Bytes with their length.
    pub fn bytes(&mut self) -> Result<&'a [u8], EnvError> {
        let n = self.count(1)?;
        self.take(n)
    }
    /// A string with its length.
    pub fn str(&mut self) -> Result<String, EnvError> {
        let what = self.what;
        String::from_utf8(self.bytes()?.to_vec()).map_err(|_| bad(format!("{what}: a string is not UTF-8")))
    }
    /// Config values by key.
    pub fn overrides(&mut self) -> Result<Overrides, EnvError> {
        let n = self.count(10)?;
        let mut o = Overrides::new();
        for _ in 0..n {
            let k = self.str()?;
            let v = match self.u8()? {
                0 => Value::Flag(self.flag()?),
                1 => Value::Integer(self.u64()? as i64),
                2 => Value::Number(self.f64()?),
                3 => Value::Text(self.str()?),
                t => return Err(bad(format!("{}: config value tag {t} is unknown", self.what))),
            };
            o.insert(k, v);
        }
        Ok(o)
    }
    /// Refuses trailing bytes.
    pub fn finish(self) -> Result<(), EnvError> {
        if self.buf.is_empty() {
            Ok(())
        } else {
            Err(bad(format!("{}: {} unexpected trailing bytes", self.what, self.buf.len())))
        }
    }
}

/// Wraps a body in the header and the hash; returns the bytes and the hash.
pub fn seal(body: &[u8]) -> (Vec<u8>, u64) {
    let mut w = Writer::new();
    w.buf.extend_from_slice(MAGIC);
    w.u32(FORMAT);
    w.str(SOFTWARE_VERSION);
    w.bytes(body);
    let mut out = w.into_bytes();
    let hash = fnv1a(&out);
    out.extend_from_slice(&hash.to_le_bytes());
    (out, hash)
}

/// Checks the header and the hash and returns the body and the hash.
pub fn open(bytes: &[u8]) -> Result<(&[u8], u64), EnvError> {
    if bytes.len() < MAGIC.len() + 4 + 8 + 8 + 8 || &bytes[..MAGIC.len()] != MAGIC {
        return Err(bad("not a pmtg snapshot (it does not start with PMTGSNAP)"));
    }
    let (content, tail) = bytes.split_at(bytes.len() - 8);
    let stored = u64::from_le_bytes(tail.try_into().expect("8 bytes"));
    let mut r = Reader::new(&content[MAGIC.len()..], "snapshot header");
    let format = r.u32()?;
    if format != FORMAT {
        return Err(bad(format!("format {format}, this server reads format {FORMAT}")));
    }
    let version = r.str()?;
    if version != SOFTWARE_VERSION {
        return Err(bad(format!(
            "written by pmtg {version:?}, this server is {SOFTWARE_VERSION:?}; snapshots move only between servers of one version"
        )));
    }
    if fnv1a(content) != stored {
        return Err(bad("corrupted: its hash does not match its contents"));
    }
    let body = r.bytes()?;
    r.finish()?;
    Ok((body, stored))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_round_trip_and_bad_input_is_refused() {
        let mut w = Writer::new();
        w.f64s(&[1.5, f64::MIN_POSITIVE]);
        w.f32s(&[-0.0, 3.25]);
        let o = Overrides::from([
            ("a".to_owned(), Value::Flag(true)),
            ("b".to_owned(), Value::Integer(-3)),
            ("c".to_owned(), Value::Number(0.1)),
            ("d".to_owned(), Value::Text("walk".into())),
        ]);
        w.overrides(&o);
        let (sealed, hash) = seal(&w.into_bytes());
        let (body, h) = open(&sealed).unwrap();
        assert_eq!(h, hash);
        let mut r = Reader::new(body, "t");
        assert_eq!(r.f64s().unwrap(), vec![1.5, f64::MIN_POSITIVE]);
        assert_eq!(
            r.f32s().unwrap().iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            vec![(-0.0f32).to_bits(), 3.25f32.to_bits()]
        );
        assert_eq!(r.overrides().unwrap(), o);
        r.finish().unwrap();

        let msg = |b: &[u8]| open(b).unwrap_err().to_string();
        assert!(
            msg(&sealed[..sealed.len() - 3]).contains("corrupted")
                || msg(&sealed[..sealed.len() - 3]).contains("truncated")
        );
        let mut flipped = sealed.clone();
        flipped[30] ^= 4;
        assert!(msg(&flipped).contains("corrupted"), "{}", msg(&flipped));
        assert!(msg(b"hello").contains("not a pmtg snapshot"));
        let mut other = sealed.clone();
        other[8] = 9; // the format
        assert!(msg(&other).contains("format 9"), "{}", msg(&other));
        // A count larger than the input is refused, not allocated.
        let mut w = Writer::new();
        w.u64(u64::MAX);
        assert!(Reader::new(&w.into_bytes(), "t").f64s().unwrap_err().to_string().contains("exceeds"));
    }
}
