"""The estimator study: refining the estimator grid gives 6r+1 estimates and more states,
and on a short horizon the DTMC and the exact-filter simulation are close."""

from __future__ import annotations


from generator.studies.approximation import estimator_tradeoff


def test_estimator_tradeoff_small(params):
    df = estimator_tradeoff(
        params.replace("game.rounds", 3), resolutions=(1, 2), models=("single-round",), paths=4000, seed=3
    )
    assert sorted(set(df["resolution"])) == [1, 2]
    est = df.groupby("resolution")["estimates"].first()
    assert est[1] == 7 and est[2] == 13  # grid 1, 1+1/r, ..., 7: 6r+1 points
    states = df.groupby("resolution")["states"].first()
    assert states[2] > states[1]
    # after 3 rounds the estimate has moved at most a few grid steps: both agree closely
    for _, r in df.iterrows():
        assert abs(r["dtmc"] - r["exact_filter_sim"]) <= r["ci95"] + 0.05 * abs(r["dtmc"]), r["metric"]
