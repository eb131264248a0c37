//! Built-in scenarios, embedded from `model/scenarios/*.toml` so that
//! the files stay readable examples for users writing their own.

const BUILTINS: &[(&str, &str)] = &[
    ("balance-body", include_str!("../scenarios/balance-body.toml")),
    ("balance-body-lqr", include_str!("../scenarios/balance-body-lqr.toml")),
    ("paper-fig2", include_str!("../scenarios/paper-fig2.toml")),
    ("paper-fig3", include_str!("../scenarios/paper-fig3.toml")),
    ("paper-fig2-body", include_str!("../scenarios/paper-fig2-body.toml")),
    ("paper-fig3-body", include_str!("../scenarios/paper-fig3-body.toml")),
    ("paper-row-on-body", include_str!("../scenarios/paper-row-on-body.toml")),
    ("cyberpod-fig3-body", include_str!("../scenarios/cyberpod-fig3-body.toml")),
    ("paper-fig3-body-real", include_str!("../scenarios/paper-fig3-body-real.toml")),
    ("paper-fig3-body-real-60s", include_str!("../scenarios/paper-fig3-body-real-60s.toml")),
    ("cyberpod-fig3-body-real", include_str!("../scenarios/cyberpod-fig3-body-real.toml")),
    ("open-loop-yaw", include_str!("../scenarios/open-loop-yaw.toml")),
    ("hold-position-real", include_str!("../scenarios/hold-position-real.toml")),
    ("velocity-steps", include_str!("../scenarios/velocity-steps.toml")),
    ("turn-in-place", include_str!("../scenarios/turn-in-place.toml")),
    ("figure-eight", include_str!("../scenarios/figure-eight.toml")),
    ("figure-eight-lqr", include_str!("../scenarios/figure-eight-lqr.toml")),
    ("cyberpod-hold-position-real", include_str!("../scenarios/cyberpod-hold-position-real.toml")),
    ("cyberpod-velocity-steps", include_str!("../scenarios/cyberpod-velocity-steps.toml")),
    ("cyberpod-turn-in-place", include_str!("../scenarios/cyberpod-turn-in-place.toml")),
    ("cyberpod-figure-eight", include_str!("../scenarios/cyberpod-figure-eight.toml")),
];

/// The scenario `balbot run` uses when none is named.
pub const DEFAULT_SCENARIO: &str = "balance-body";

pub fn names() -> Vec<&'static str> {
    BUILTINS.iter().map(|(name, _)| *name).collect()
}

pub fn scenario_text(name: &str) -> Option<&'static str> {
    BUILTINS.iter().find(|(n, _)| *n == name).map(|(_, text)| *text)
}
