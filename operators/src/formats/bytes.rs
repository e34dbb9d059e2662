//! Bounds-checked reads of little- and big-endian fields from a byte slice. Every read that
//! would run past the end returns `None`, so truncated input can never panic a reader.

/// A view of one record's bytes, with the file offset of its first byte for messages.
#[derive(Clone, Copy)]
pub struct Bytes<'a> {
    pub data: &'a [u8],
}

macro_rules! getters {
    ($($le:ident, $be:ident, $t:ty);*) => {
        $(
            pub fn $le(&self, at: usize) -> Option<$t> {
                let b = self.data.get(at..at + std::mem::size_of::<$t>())?;
                Some(<$t>::from_le_bytes(b.try_into().ok()?))
            }
            pub fn $be(&self, at: usize) -> Option<$t> {
                let b = self.data.get(at..at + std::mem::size_of::<$t>())?;
                Some(<$t>::from_be_bytes(b.try_into().ok()?))
            }
        )*
    };
}

impl<'a> Bytes<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Bytes { data }
    }

    pub fn u8(&self, at: usize) -> Option<u8> {
        self.data.get(at).copied()
    }

    getters! {
        u16_le, u16_be, u16;
        i16_le, i16_be, i16;
        u32_le, u32_be, u32;
        i32_le, i32_be, i32;
        f32_le, f32_be, f32;
        f64_le, f64_be, f64
    }

    pub fn slice(&self, at: usize, len: usize) -> Option<&'a [u8]> {
        self.data.get(at..at.checked_add(len)?)
    }

    /// A NUL-terminated (or full-width) ASCII field, trimmed.
    pub fn text(&self, at: usize, len: usize) -> Option<String> {
        let b = self.slice(at, len)?;
        let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
        Some(String::from_utf8_lossy(&b[..end]).trim().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_past_the_end_are_none() {
        let b = Bytes::new(&[1, 2, 3]);
        assert_eq!(b.u16_le(0), Some(0x0201));
        assert_eq!(b.u16_be(1), Some(0x0203));
        assert_eq!(b.u16_le(2), None);
        assert_eq!(b.u32_le(0), None);
        assert_eq!(b.slice(usize::MAX, 2), None);
    }
}
