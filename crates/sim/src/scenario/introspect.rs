//! The keys a scenario file may hold, read from the types themselves: a
//! deserializer that answers every field with a placeholder and records
//! the field's path and kind. The reference table ([`super::keys`]) is
//! checked against this list, so that a key added to a section without an
//! entry in the table (its unit, range and description) fails a test.
//!
//! It sees what `#[derive(Deserialize)]` sees: named fields of structs,
//! `Option`s, numbers, strings, booleans and unit enums. A field that is
//! `#[serde(flatten)]`ed or deserialized by `deserialize_any` cannot be
//! listed and is reported as [`Kind::Unknown`].

use std::cell::RefCell;
use std::string::{String, ToString};
use std::vec::Vec;

use serde::de::value::{Error, SeqDeserializer, StrDeserializer};
use serde::de::{self, DeserializeSeed, IntoDeserializer, MapAccess, Visitor};
use serde::forward_to_deserialize_any;

/// What a key holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A floating-point number.
    Float,
    /// An integer.
    Integer,
    /// A string.
    String,
    /// `true` or `false`.
    Bool,
    /// A list.
    List,
    /// Something this deserializer cannot look into.
    Unknown,
}

/// One leaf key of a scenario file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    /// Its dotted path, e.g. `plant.gauge_mm`.
    pub path: String,
    /// What it holds.
    pub kind: Kind,
    /// It may be left out (an `Option`: no default value).
    pub optional: bool,
}

/// Every leaf key that `T` deserializes, in declaration order.
///
/// # Errors
/// The message of a `Deserialize` implementation that refused the
/// placeholders.
pub fn fields<'de, T: de::Deserialize<'de>>() -> Result<Vec<Field>, String> {
    let out = RefCell::new(Vec::new());
    T::deserialize(Recorder {
        path: String::new(),
        optional: false,
        out: &out,
    })
    .map_err(|e| e.to_string())?;
    Ok(out.into_inner())
}

struct Recorder<'a> {
    path: String,
    optional: bool,
    out: &'a RefCell<Vec<Field>>,
}

impl Recorder<'_> {
    fn record(&self, kind: Kind) {
        self.out.borrow_mut().push(Field {
            path: self.path.clone(),
            kind,
            optional: self.optional,
        });
    }
}

impl<'de> de::Deserializer<'de> for Recorder<'_> {
    type Error = Error;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.record(Kind::Unknown);
        visitor.visit_unit()
    }

    fn deserialize_bool<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.record(Kind::Bool);
        visitor.visit_bool(false)
    }

    fn deserialize_f32<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.record(Kind::Float);
        visitor.visit_f32(0.0)
    }

    fn deserialize_f64<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.record(Kind::Float);
        visitor.visit_f64(0.0)
    }

    fn deserialize_u8<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.deserialize_u64(visitor)
    }

    fn deserialize_u16<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.deserialize_u64(visitor)
    }

    fn deserialize_u32<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.deserialize_u64(visitor)
    }

    fn deserialize_u64<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.record(Kind::Integer);
        visitor.visit_u64(0)
    }

    fn deserialize_i8<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.deserialize_u64(visitor)
    }

    fn deserialize_i16<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.deserialize_u64(visitor)
    }

    fn deserialize_i32<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.deserialize_u64(visitor)
    }

    fn deserialize_i64<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.deserialize_u64(visitor)
    }

    fn deserialize_str<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.record(Kind::String);
        visitor.visit_str("")
    }

    fn deserialize_string<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.deserialize_str(visitor)
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        visitor.visit_some(Recorder {
            optional: true,
            ..self
        })
    }

    fn deserialize_seq<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        self.record(Kind::List);
        visitor.visit_seq(SeqDeserializer::<_, Error>::new(core::iter::empty::<u8>()))
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, Error> {
        visitor.visit_newtype_struct(self)
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Error> {
        visitor.visit_map(Fields {
            parent: self,
            fields,
            next: 0,
        })
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Error> {
        self.record(Kind::String);
        let first: StrDeserializer<'_, Error> =
            variants.first().copied().unwrap_or("").into_deserializer();
        visitor.visit_enum(first)
    }

    forward_to_deserialize_any! {
        i128 u128 char bytes byte_buf unit unit_struct tuple tuple_struct map identifier ignored_any
    }
}

/// A struct's fields, each answered by a [`Recorder`] one level down.
struct Fields<'a> {
    parent: Recorder<'a>,
    fields: &'static [&'static str],
    next: usize,
}

impl<'de> MapAccess<'de> for Fields<'_> {
    type Error = Error;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, Error> {
        match self.fields.get(self.next) {
            Some(&name) => {
                let key: StrDeserializer<'_, Error> = name.into_deserializer();
                seed.deserialize(key).map(Some)
            }
            None => Ok(None),
        }
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, Error> {
        let name = self.fields.get(self.next).copied().unwrap_or("");
        self.next = self.next.saturating_add(1);
        let path = if self.parent.path.is_empty() {
            name.to_string()
        } else {
            format!("{}.{name}", self.parent.path)
        };
        seed.deserialize(Recorder {
            path,
            optional: self.parent.optional,
            out: self.parent.out,
        })
    }
}
