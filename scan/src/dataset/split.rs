//! Splits by object: test objects never appear in training.

use serde::{Deserialize, Serialize};

use crate::scene::BuiltinObject;

/// A dataset split.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    Train,
    Val,
    Test,
}

impl Split {
    pub const ALL: [Split; 3] = [Split::Train, Split::Val, Split::Test];

    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }

    pub fn from_name(s: &str) -> Option<Split> {
        Split::ALL.into_iter().find(|x| x.name() == s)
    }

    /// The objects of this split. Test holds the paper's test objects (test field,
    /// gnome, David ≈ bust); val holds the relief; train the rest.
    pub fn objects(self) -> &'static [BuiltinObject] {
        match self {
            Split::Train => &[
                BuiltinObject::Vase,
                BuiltinObject::Blob,
                BuiltinObject::Sphere,
                BuiltinObject::Box,
                BuiltinObject::Plane,
            ],
            Split::Val => &[BuiltinObject::Relief],
            Split::Test => &[
                BuiltinObject::TestField,
                BuiltinObject::Gnome,
                BuiltinObject::Bust,
            ],
        }
    }

    /// The split an object belongs to.
    pub fn of(object: BuiltinObject) -> Split {
        Split::ALL
            .into_iter()
            .find(|s| s.objects().contains(&object))
            .unwrap_or(Split::Train)
    }
}
