# The paper's claims (sections 6.3 and 6.4), as data: what each says and what it compares.
#
# sb3_teampref.experiments.claim_set reads this file (load_claims); sb3_teampref.experiments.claims
# measures every claim on a grid's finished cells (evaluate_claims); claims.md lists them in this order. How a comparison
# is measured and decided (the normalised score, the readings, the two protocols, the t-intervals
# and exact permutation p, the verdict rule, the combination over comparisons) is the code's; the
# file says only which groups a claim compares, on which envs, against which threshold.
# A grid spec's `claims:` key names another file of this layout, whose claims its report measures.
#
# Top-level keys:
#   paper_methods: the paper's methods. A claim with `scoped: true` is about all of them: where a
#                  grid measured fewer, its verdict says which ("PEBBLE only").
#   claims:        the claims, each a mapping:
#     number:   its number (claims.md's "#"), unique.
#     text:     the claim, as claims.md writes it.
#     compare:  the comparisons whose verdicts decide it (each claimed above 0; the claim holds when
#               every one holds, and does not hold when one does not). Each has one of the keys:
#                 conditions: [a, b]   condition a minus condition b, per method of the grid and env
#                 drop: c              within each cell of condition c: the last evaluation at or
#                                      before the access budget step minus the next one, per method
#                                      and env
#                 at_least: x          the normalised score of `condition` at least x, per method
#                                      and env (needs `condition`)
#                 methods: [a, b]      method a minus method b under `condition`, per env, where the
#                                      grid has both (needs `condition`)
#               and may have:
#                 condition: the condition of both groups (at_least, methods)
#                 pooled:    also rliable's pooled IQM over the envs, where enough runs pool
#                            (conditions, methods; it decides nothing)
#                 requires:  {conditions: [...], methods: [...]}: measured only where the grid
#                            has all of these
#               The per-method comparisons (conditions, drop, at_least) are listed method by
#               method, env by env, in this order; the methods comparisons after them.
#     requires: {conditions: [...], methods: [...]}: the claim is measured only where the grid
#               has all of these (else "not measured").
#     envs:     only these envs, in this order (default: the grid's).
#     scoped:   true (the default) when the claim is about every paper method.
#     note:     a sentence claims.md writes under the claim's table.
paper_methods: [pebble, rune, surf]
claims:
  - number: 1
    text: Specified Orchestration beats Human Flexibility with 3 policies.
    compare:
      - conditions: [specified, flexible]
        pooled: true
  - number: 2
    text: No access falls below Specified Orchestration, for every method.
    compare:
      - conditions: [specified, no_access]
        pooled: true
  - number: 3
    text: Partial access drops once access ends, and ends between no access and full access.
    requires: {conditions: [partial_access]}
    compare:
      - drop: partial_access
      - conditions: [partial_access, no_access]
        requires: {conditions: [no_access, specified]}
      - conditions: [specified, partial_access]
        requires: {conditions: [no_access, specified]}
  - number: 4
    text: Under Specified Orchestration, RUNE >= SURF and PEBBLE on Walker, Hopper, Ant and Swimmer.
    requires: {conditions: [specified], methods: [rune]}
    envs: [MAWalker-v0, MAHopper-v0, MAAnt-v0, MASwimmer-v0]
    scoped: false
    note: "holds: RUNE above the other by the rule; inconclusive: equal within seed noise, as >= allows."
    compare:
      - methods: [rune, surf]
        condition: specified
        pooled: true
      - methods: [rune, pebble]
        condition: specified
        pooled: true
  - number: 5
    text: Under Specified Orchestration, all three methods reach near-optimal returns.
    requires: {conditions: [specified]}
    compare:
      - at_least: 0.9
        condition: specified
