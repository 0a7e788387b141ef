"""Component Gaussians ``(east_mean, east_std, north_mean, north_std)``, m/s, from slack water
to a strong flow: the cases the speed's combination and its quantiles are both checked on
against seeded draws."""

SLACK_TO_STRONG = [
    (0.0, 0.3, 0.0, 0.1),           # slack water, unequal stds
    (0.02, 0.3, -0.01, 0.1),        # near slack: |m| << s, where |(u, v)| has its kink
    (0.3, 0.3, 0.2, 0.02),          # |m| ~ s, very unequal stds
    (2.0, 0.05, 0.0, 0.02),         # far from slack: a strong flow
    (-1.2, 0.01, 1.6, 0.2),         # far from slack, the uncertain component across the flow
]
