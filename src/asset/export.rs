//! Writing a [`Model`] as a glTF 2.0 binary (placeholder: being written).
