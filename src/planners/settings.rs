//! Every setting a planner may take, declared once: its catalogue name, its
//! type and limits, its symbol in tables and setting lines, and how a job's
//! hash holds it. The sweep, the typed job, the results files and the
//! report all read this table; a planner names the keys it takes
//! ([`super::registry::PlannerInfo`]).

use std::fmt;

use serde::{Deserialize, Serialize};

/// A planner setting. A new key is one variant here and one row of [`KEYS`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Key {
    Horizon,
    Samples,
    Temperature,
    EliteFraction,
    Iterations,
    InitStd,
    WarmStart,
    FallTermination,
}

/// What values a key takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KeyType {
    /// A whole number from 1 to `max`.
    Count { max: i64 },
    /// A finite number above 0.
    Positive,
    /// A number in (0, 1].
    Fraction,
    /// On or off; unset is off.
    Flag,
}

impl KeyType {
    /// Whether `x` is a number this type takes; the message says what it must be.
    pub fn check_number(self, x: f64) -> Result<(), String> {
        match self {
            KeyType::Fraction if !(x > 0.0 && x <= 1.0) => Err(format!("must lie in (0, 1], got {x}")),
            KeyType::Positive if !(x > 0.0 && x.is_finite()) => Err(format!("must be a positive number, got {x} (fix: use a value > 0)")),
            _ => Ok(()),
        }
    }
}

/// One key's declaration.
#[derive(Debug)]
pub struct KeyInfo {
    pub key: Key,
    /// Its name in catalogues, overrides and results files.
    pub name: &'static str,
    pub ty: KeyType,
    /// How setting lines and tables write it (`H`, `τ`).
    pub symbol: &'static str,
    /// Written into a job's hash as null when unset. The keys jobs were
    /// hashed with from the first results on; a key declared later leaves
    /// an unset value out, so adding one changes no stored job's id.
    pub null_in_hash: bool,
}

/// Every key, in the order job hashes and results files hold them (part of
/// every job's id: append, never reorder). The count limits are far past
/// the paper's largest (S = 25,600, H = 30).
pub const KEYS: [KeyInfo; 8] = [
    KeyInfo { key: Key::Horizon, name: "horizon", ty: KeyType::Count { max: 10_000 }, symbol: "H", null_in_hash: true },
    KeyInfo { key: Key::Samples, name: "samples", ty: KeyType::Count { max: 1_000_000 }, symbol: "S", null_in_hash: true },
    KeyInfo { key: Key::Temperature, name: "temperature", ty: KeyType::Positive, symbol: "τ", null_in_hash: true },
    KeyInfo { key: Key::EliteFraction, name: "elite_fraction", ty: KeyType::Fraction, symbol: "E", null_in_hash: true },
    KeyInfo { key: Key::Iterations, name: "iterations", ty: KeyType::Count { max: 1_000 }, symbol: "I", null_in_hash: true },
    KeyInfo { key: Key::InitStd, name: "init_std", ty: KeyType::Positive, symbol: "σ_init", null_in_hash: true },
    KeyInfo { key: Key::WarmStart, name: "warm_start", ty: KeyType::Flag, symbol: "warm", null_in_hash: false },
    KeyInfo { key: Key::FallTermination, name: "fall_termination", ty: KeyType::Flag, symbol: "fall_term", null_in_hash: false },
];

impl Key {
    pub fn info(self) -> &'static KeyInfo {
        KEYS.iter().find(|k| k.key == self).expect("every key is declared in KEYS")
    }

    pub fn name(self) -> &'static str {
        self.info().name
    }

    pub fn named(name: &str) -> Option<Key> {
        KEYS.iter().find(|k| k.name == name).map(|k| k.key)
    }

    fn index(self) -> usize {
        KEYS.iter().position(|k| k.key == self).expect("every key is declared in KEYS")
    }
}

/// One setting's value, of its key's type. Read from a catalogue as it is
/// written: `true`, `4` or `0.5`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(untagged, expecting = "a setting: true or false, a whole number, or a number")]
pub enum SettingValue {
    Count(usize),
    Number(f64),
    Flag(bool),
}

impl Serialize for SettingValue {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match *self {
            SettingValue::Count(n) => s.serialize_u64(n as u64),
            SettingValue::Number(x) => s.serialize_f64(x),
            SettingValue::Flag(b) => s.serialize_bool(b),
        }
    }
}

impl fmt::Display for SettingValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SettingValue::Count(n) => write!(f, "{n}"),
            SettingValue::Number(x) => write!(f, "{x}"),
            SettingValue::Flag(b) => write!(f, "{b}"),
        }
    }
}

/// A planner's resolved settings: a value or nothing for every key.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Settings([Option<SettingValue>; KEYS.len()]);

impl Settings {
    pub fn get(&self, key: Key) -> Option<SettingValue> {
        self.0[key.index()]
    }

    pub fn with(mut self, key: Key, value: SettingValue) -> Self {
        self.0[key.index()] = Some(value);
        self
    }

    pub fn count(&self, key: Key) -> Option<usize> {
        match self.get(key) {
            Some(SettingValue::Count(n)) => Some(n),
            _ => None,
        }
    }

    pub fn number(&self, key: Key) -> Option<f64> {
        match self.get(key) {
            Some(SettingValue::Number(x)) => Some(x),
            _ => None,
        }
    }

    pub fn flag(&self, key: Key) -> Option<bool> {
        match self.get(key) {
            Some(SettingValue::Flag(b)) => Some(b),
            _ => None,
        }
    }

    /// A count a planner cannot do without (the sweep has made sure it is set).
    pub fn required_count(&self, key: Key) -> Result<usize, String> {
        self.count(key).ok_or_else(|| format!("the planner needs `{}`, a whole number, and it is unset", key.name()))
    }

    /// A number a planner cannot do without.
    pub fn required_number(&self, key: Key) -> Result<f64, String> {
        self.number(key).ok_or_else(|| format!("the planner needs `{}`, a number, and it is unset", key.name()))
    }

    /// Sets `name` to `value` for `planner`, converting a whole number to a
    /// number where the key takes one: for settings a catalogue gives by
    /// name. Only the planner's own keys and options: the common options are
    /// the ground-truth model's, set by the sweep.
    pub fn set_named(self, planner: super::PlannerKind, name: &str, value: SettingValue) -> Result<Self, String> {
        let own: Vec<Key> = planner.info().map_or(vec![], |p| p.keys.iter().chain(p.options).copied().collect());
        let key = Key::named(name).filter(|k| own.contains(k)).ok_or_else(|| {
            let takes: Vec<&str> = own.iter().map(|k| k.name()).collect();
            format!("`{name}`: {planner} takes no such setting (fix: one of {})", takes.join(", "))
        })?;
        let value = match (key.info().ty, value) {
            (KeyType::Count { max }, SettingValue::Count(n)) if n >= 1 && n as u64 <= max as u64 => value,
            (KeyType::Count { max }, v) => return Err(format!("`{name}`: a whole number from 1 to {max}, got {v}")),
            (KeyType::Positive | KeyType::Fraction, SettingValue::Count(n)) => SettingValue::Number(n as f64),
            (KeyType::Positive | KeyType::Fraction, SettingValue::Number(_)) => value,
            (KeyType::Flag, SettingValue::Flag(_)) => value,
            (ty, v) => return Err(format!("`{name}`: expected {ty:?}, got {v}")),
        };
        if let SettingValue::Number(x) = value {
            key.info().ty.check_number(x).map_err(|e| format!("`{name}`: {e}"))?;
        }
        Ok(self.with(key, value))
    }

    /// Every key with its value, `None` where unset, in [`KEYS`]'s order.
    pub fn entries(&self) -> impl Iterator<Item = (&'static KeyInfo, Option<SettingValue>)> + '_ {
        KEYS.iter().zip(self.0.iter().copied())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_key_is_declared_once_by_its_own_variant() {
        for (i, k) in KEYS.iter().enumerate() {
            assert_eq!(k.key.index(), i);
            assert_eq!(Key::named(k.name), Some(k.key));
        }
        assert_eq!(Key::named("horizons"), None);
    }

    #[test]
    fn typed_reads_see_only_their_type() {
        let s = Settings::default().with(Key::Horizon, SettingValue::Count(10)).with(Key::Temperature, SettingValue::Number(0.1));
        assert_eq!(s.count(Key::Horizon), Some(10));
        assert_eq!(s.number(Key::Horizon), None);
        assert_eq!(s.required_number(Key::Temperature), Ok(0.1));
        assert!(s.required_count(Key::Samples).unwrap_err().contains("`samples`"));
    }
}
