//! Whether every float in a serialisable value is finite, without writing it anywhere: a
//! [`serde::Serializer`] that only looks at the numbers.
//!
//! serde_json writes a float that is not finite as `null`, which does not read back as a
//! number; with the workspace's `float_roundtrip` every finite float reads back bit for bit. So
//! for the derived `Serialize`/`Deserialize` of a checkpoint, "reads back equal" is "every float
//! is finite", which this checks in one pass over the value instead of parsing the whole JSON
//! text again (`crate::checkpoint`).

use serde::ser::{self, Serialize};

/// Whether every `f32` and `f64` in `value` is finite. A value whose `Serialize` fails counts as
/// not finite (it would not be written either).
pub(crate) fn all_finite<T: Serialize + ?Sized>(value: &T) -> bool {
    let mut check = Check { finite: true };
    value.serialize(&mut check).is_ok() && check.finite
}

struct Check {
    finite: bool,
}

#[derive(Debug)]
struct Failed(String);

impl std::fmt::Display for Failed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Failed {}

impl ser::Error for Failed {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        Failed(msg.to_string())
    }
}

type Res = Result<(), Failed>;

/// The starts of the compound values: the checker itself checks their parts.
macro_rules! open_compounds {
    ($($method:ident ($($ty:ty),*)),* $(,)?) => {$(
        fn $method(self, $(_: $ty),*) -> Result<Self, Failed> {
            Ok(self)
        }
    )*};
}

/// The scalars that hold no float: nothing to check.
macro_rules! ignore_scalars {
    ($($method:ident ($ty:ty)),* $(,)?) => {$(
        fn $method(self, _: $ty) -> Res {
            Ok(())
        }
    )*};
}

impl ser::Serializer for &mut Check {
    type Ok = ();
    type Error = Failed;
    type SerializeSeq = Self;
    type SerializeTuple = Self;
    type SerializeTupleStruct = Self;
    type SerializeTupleVariant = Self;
    type SerializeMap = Self;
    type SerializeStruct = Self;
    type SerializeStructVariant = Self;

    fn serialize_f32(self, v: f32) -> Res {
        self.finite &= v.is_finite();
        Ok(())
    }
    fn serialize_f64(self, v: f64) -> Res {
        self.finite &= v.is_finite();
        Ok(())
    }
    ignore_scalars!(
        serialize_bool(bool),
        serialize_i8(i8),
        serialize_i16(i16),
        serialize_i32(i32),
        serialize_i64(i64),
        serialize_u8(u8),
        serialize_u16(u16),
        serialize_u32(u32),
        serialize_u64(u64),
        serialize_char(char),
        serialize_str(&str),
        serialize_bytes(&[u8]),
    );
    fn serialize_none(self) -> Res {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Res {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Res {
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> Res {
        Ok(())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> Res {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, value: &T) -> Res {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        value: &T,
    ) -> Res {
        value.serialize(self)
    }
    open_compounds!(
        serialize_seq(Option<usize>),
        serialize_tuple(usize),
        serialize_tuple_struct(&'static str, usize),
        serialize_tuple_variant(&'static str, u32, &'static str, usize),
        serialize_map(Option<usize>),
        serialize_struct(&'static str, usize),
        serialize_struct_variant(&'static str, u32, &'static str, usize),
    );
}

/// The compound serialisers: each element, field, key or value is checked in turn.
macro_rules! check_each {
    ($($trait:ident :: $method:ident ($($name:ty)?)),* $(,)?) => {$(
        impl ser::$trait for &mut Check {
            type Ok = ();
            type Error = Failed;
            fn $method<T: Serialize + ?Sized>(&mut self, $(_: $name,)? value: &T) -> Res {
                value.serialize(&mut **self)
            }
            fn end(self) -> Res {
                Ok(())
            }
        }
    )*};
}

check_each!(
    SerializeSeq::serialize_element(),
    SerializeTuple::serialize_element(),
    SerializeTupleStruct::serialize_field(),
    SerializeTupleVariant::serialize_field(),
    SerializeStruct::serialize_field(&'static str),
    SerializeStructVariant::serialize_field(&'static str),
);

impl ser::SerializeMap for &mut Check {
    type Ok = ();
    type Error = Failed;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Res {
        key.serialize(&mut **self)
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Res {
        value.serialize(&mut **self)
    }
    fn end(self) -> Res {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::all_finite;
    use serde::Serialize;
    use std::collections::BTreeMap;

    #[derive(Serialize)]
    enum Shape {
        Point,
        Circle { r: f64 },
        Pair(f32, f64),
    }

    #[derive(Serialize)]
    struct Nested {
        name: String,
        values: Vec<f64>,
        maybe: Option<f64>,
        shapes: Vec<Shape>,
        table: BTreeMap<String, (u32, f64)>,
    }

    fn nested(bad: Option<usize>) -> Nested {
        let mut floats = [1.5, -0.0, 2e300, 7.0, 8.0, 9.0];
        if let Some(i) = bad {
            floats[i] = if i % 2 == 0 { f64::NAN } else { f64::INFINITY };
        }
        let mut table = BTreeMap::new();
        table.insert("a".to_string(), (3, floats[4]));
        Nested {
            name: "n".into(),
            values: vec![floats[0], floats[1]],
            maybe: Some(floats[2]),
            shapes: vec![
                Shape::Point,
                Shape::Circle { r: floats[3] },
                Shape::Pair(floats[5] as f32, 1.0),
            ],
            table,
        }
    }

    /// A non-finite float anywhere (a sequence, an option, a struct variant, a map value, a
    /// tuple variant, an `f32`) is found; finite values, `None` and `-0.0` pass. And the checker
    /// agrees with a JSON round trip.
    #[test]
    fn a_non_finite_float_anywhere_is_found() {
        assert!(all_finite(&nested(None)));
        for i in 0..6 {
            let v = nested(Some(i));
            assert!(!all_finite(&v), "float {i}");
            let text = serde_json::to_string(&v).unwrap();
            assert!(
                text.contains("null"),
                "serde_json writes it as null: {text}"
            );
        }
        assert!(all_finite(&Option::<f64>::None));
        assert!(!all_finite(&[0.0, f64::NEG_INFINITY]));
    }
}
