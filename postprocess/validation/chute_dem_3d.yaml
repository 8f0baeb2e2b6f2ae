# The published claims of postprocess/validation/chute_dem_3d.py, one entry per validation row
# (read by core.load_specs). A band segflow chooses says why in the comment above its entry.

chute-inverts:
  claim: a layered bed (large below small) mixes, then inverts
  quantity: final α (mean of the last quarter), every layered run combined
  published:
    kind: above
    value: 0.5
    text: 'inverts: α → > 0.5 (large on top)'
    tolerance: bound
    cite: section 3.1, eq. 5, figures 2–3 (α_∞ > 0.5 in all cases)
  estimator: α(t) of eq. 5 from the species' centres of mass; final α = mean of the last quarter
    (error from 4 blocks); every layered run enters, combined with the Birge inflation

chute-slope:
  claim: α(t) rises faster on steeper slopes
  quantity: change of 1/τ of α(t) = α_f + (α_0 − α_f) e^(−t/τ) across the slopes
  published:
    kind: above
    value: 0.0
    text: faster rise (1/τ) on the steeper slope (> 0)
    tolerance: bound
    cite: section 3.1, figure 2 (group I, μ = 0.4)
  estimator: relaxation rate of α(t) over the whole run; at each friction a weighted line through
    every run's rate against θ, times the θ range; frictions combined

chute-friction:
  claim: final α grows with the friction coefficient (0.1 ≤ μ ≤ 0.5)
  quantity: change of final α across the frictions
  published:
    kind: above
    value: 0.0
    text: final α larger for the larger friction (> 0)
    tolerance: bound
    cite: section 3.1, figures 3–4 (group II, μ = 0.1–0.5)
  estimator: final α of every layered run with 0.1 ≤ μ ≤ 0.5; at each slope a weighted line against
    μ, times the μ range; slopes combined

chute-contacts:
  claim: tracked small grains sink with fewer contacts than rising large ones
  quantity: mean contacts, rising large − sinking small
  published:
    kind: above
    value: 0.0
    text: rising large grains have more contacts (> 0)
    tolerance: bound
    cite: section 4, figures 6–7 (≈ 3 against ≈ 8 contacts)
  estimator: contacts per frame over the whole run of the small grains that sank most and the
    large grains that rose most, every tracked run combined

chute-onset:
  claim: after a delay, segregation starts at 18–20 s (group I, μ = 0.4)
  quantity: time at which α(t) first reaches 0.05, every layered μ = 0.4 run combined [s]
  published:
    kind: range
    lo: 18.0
    hi: 20.0
    text: 18–20 s
    tolerance: paper data
    cite: 'section 3.1, figure 2 (group I: θ = 21.5–30°, μ = 0.4, 40 × 40 d_s sample 21 d_s
      deep): the delay is the rearrangement and dilation of the sample as a whole'
  estimator: first time α(t) of eq. 5 reaches 0.05 (a tenth of the mixed state's 0.5), linear
    between windows, error the window spacing over √12; runs combined; judged only on a bed of
    the study's size (the delay is the whole sample's dilation)
