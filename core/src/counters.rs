//! A run's counters, defined once: [`counters!`] declares the struct (its
//! serde shape, so the stats files), how a later session's counters fold
//! into it (the launcher's merged report) and the lines a report prints,
//! from one list of fields, each with the rule that merges it.

/// How one counter of a later session folds into the earlier one.
pub mod rule {
    /// Events counted: add.
    pub fn sum(a: &mut u64, b: &u64) {
        *a += *b;
    }
    /// A longest stretch: keep the longer.
    pub fn max(a: &mut u64, b: &u64) {
        *a = (*a).max(*b);
    }
    /// The tick something first happened: keep the earliest session's.
    pub fn first(a: &mut Option<u64>, b: &Option<u64>) {
        if a.is_none() {
            *a = *b;
        }
    }
    /// The tick something last happened: keep the latest session's.
    pub fn last(a: &mut Option<u64>, b: &Option<u64>) {
        if b.is_some() {
            *a = *b;
        }
    }
    /// Something that happened at all.
    pub fn any(a: &mut bool, b: &bool) {
        *a |= *b;
    }
}

/// A counter's value as a report prints it.
pub trait Show {
    fn show(&self) -> String;
}

impl Show for u64 {
    fn show(&self) -> String {
        self.to_string()
    }
}

impl Show for bool {
    fn show(&self) -> String {
        self.to_string()
    }
}

impl Show for Option<u64> {
    fn show(&self) -> String {
        self.map_or_else(|| "-".to_string(), |v| v.to_string())
    }
}

/// Declare a counters struct: each field as `rule name: type,` with its
/// doc comment, `rule` one of [`rule`]'s functions. Generates the struct
/// (`Default`, serde, every field defaulted when a file lacks it),
/// `absorb` and `entries`.
#[macro_export]
macro_rules! counters {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $(#[doc = $doc:literal])* $rule:ident $field:ident : $ty:ty, )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
        pub struct $name {
            $( $(#[doc = $doc])* #[serde(default)] pub $field: $ty, )*
        }

        impl $name {
            /// Fold a later session's counters in, each by its rule.
            pub fn absorb(&mut self, later: &Self) {
                $( $crate::counters::rule::$rule(&mut self.$field, &later.$field); )*
            }

            /// Every counter's name and value, in declaration order.
            pub fn entries(&self) -> Vec<(&'static str, String)> {
                use $crate::counters::Show as _;
                vec![ $( (stringify!($field), self.$field.show()), )* ]
            }
        }
    };
}

#[cfg(test)]
mod tests {
    crate::counters! {
        /// Two sessions' worth of test counters.
        pub struct Demo {
            /// Events.
            sum events: u64,
            /// Longest stretch.
            max longest: u64,
            first first_tick: Option<u64>,
            last last_tick: Option<u64>,
            any stopped: bool,
        }
    }

    #[test]
    fn each_field_merges_by_its_rule() {
        let mut a = Demo { events: 2, longest: 5, first_tick: Some(7), last_tick: Some(9), stopped: false };
        let b = Demo { events: 3, longest: 4, first_tick: Some(1), last_tick: None, stopped: true };
        a.absorb(&b);
        assert_eq!(a, Demo { events: 5, longest: 5, first_tick: Some(7), last_tick: Some(9), stopped: true });
        let c = Demo { last_tick: Some(11), ..Demo::default() };
        a.absorb(&c);
        assert_eq!(a.last_tick, Some(11));
        let names: Vec<_> = a.entries().into_iter().map(|(n, _)| n).collect();
        assert_eq!(names, ["events", "longest", "first_tick", "last_tick", "stopped"]);
        assert_eq!(Demo::default().entries()[2].1, "-");
    }
}
