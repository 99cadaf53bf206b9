//! Named observation groups laid out in one flat vector.

use std::ops::Range;

/// One named slice of an observation vector.
#[derive(Clone, Debug, PartialEq)]
pub struct ObsGroup {
    pub name: &'static str,
    pub offset: usize,
    pub len: usize,
}

/// The layout of a flat observation: groups in order, no gaps.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObsLayout {
    groups: Vec<ObsGroup>,
}

impl ObsLayout {
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends a group of `len` numbers.
    pub fn with(mut self, name: &'static str, len: usize) -> Self {
        let offset = self.len();
        self.groups.push(ObsGroup { name, offset, len });
        self
    }

    /// Appends every group of `other` after this layout's groups.
    pub fn then(mut self, other: &ObsLayout) -> Self {
        for g in &other.groups {
            self = self.with(g.name, g.len);
        }
        self
    }

    pub fn len(&self) -> usize {
        self.groups.last().map_or(0, |g| g.offset + g.len)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn groups(&self) -> &[ObsGroup] {
        &self.groups
    }

    /// The index range of group `name`. Panics on an unknown name: layouts
    /// are fixed by the code, so a miss is a programming error.
    pub fn range(&self, name: &str) -> Range<usize> {
        self.find(name).unwrap_or_else(|| panic!("no observation group `{name}` in {:?}", self.names()))
    }

    /// The index range of group `name`, if the layout has it (a body
    /// without that group, such as the Suite's, is not an error).
    pub fn find(&self, name: &str) -> Option<Range<usize>> {
        self.groups.iter().find(|g| g.name == name).map(|g| g.offset..g.offset + g.len)
    }

    pub fn names(&self) -> Vec<&'static str> {
        self.groups.iter().map(|g| g.name).collect()
    }
}
