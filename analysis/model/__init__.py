"""The Sample-Simulate-Remember (SSR) model of Virtual Tools play, and its ablations.

Modules: ``params`` (every parameter, one frozen value), ``variants`` (full, ps, pm, sm, prior,
guess, and ssup), ``prior`` (object-based and uniform priors), ``memory`` (Gaussian-process memory
with Expected Improvement), ``policy`` (SSUP's policy-gradient memory), ``agent`` (the SSR loop),
``runner`` (many runs; process pool or Dask), ``records`` (the model CSV layout).

Speed: call ``analysis.parallel.single_thread()`` once in any process that runs the model
(the runner's workers do): with several BLAS threads on a busy machine the GP's small linear
algebra becomes many times slower.

Play a level::

    rng = numpy.random.default_rng(0)
    attempts = run_model(level, "full", ModelParams(), rng)   # list[ModelAttempt]
    attempts[-1].success, len(attempts)

Predict a participant's next placement from their earlier outcomes (the model's predictive
distribution; e.g. for log-likelihoods of human placements)::

    state = ModelState(level, "full", params)
    for tool, x, y, reward, solved in earlier:        # the participant's real outcomes so far
        state.observe_real(tool, x, y, reward, solved=solved)   # tool: name or index into state.tools
    samples = state.sample_next(200, rng)             # (200, 3): tool index, x, y
    # state is unchanged by sample_next: each draw imagines on a private copy of the memory

Lower-level pieces: ``state.propose(rng)`` (one proposal from prior + memory, no simulation),
``state.imagine(action, rng)`` (the rewards of its noisy rollouts; 1.0 = an imagined success),
``state.choose(rng)`` (the whole proposal loop; remembers what it imagined), and
``propose(prior, memory, params, rng)``.

Many runs: ``run_many(levels, variant, params, runs, seed, workers=2)`` or ``scheduler="tcp://..."``
returns ``ModelRecord`` rows; ``write_records`` / ``read_records`` handle the CSV. A run's seed is
``run_seed(seed, level.id, run_index)`` and ``run_model(..., numpy.random.default_rng(run_seed))``
replays it exactly.
"""

from analysis.model.agent import Choice, ModelAttempt, ModelState, propose, run_model
from analysis.model.memory import GPMemory
from analysis.model.params import DEFAULT_PARAMS, ModelParams
from analysis.model.prior import NoLegalPlacement, ObjectPrior, Prior, UniformPrior, model_prior
from analysis.model.records import COLUMNS, ModelRecord, read_records, records_for_run, write_records
from analysis.model.runner import run_many, run_seed
from analysis.model.variants import VARIANTS, Variant, get_variant

__all__ = [
    "COLUMNS",
    "DEFAULT_PARAMS",
    "VARIANTS",
    "Choice",
    "GPMemory",
    "ModelAttempt",
    "ModelParams",
    "ModelRecord",
    "ModelState",
    "NoLegalPlacement",
    "ObjectPrior",
    "Prior",
    "UniformPrior",
    "Variant",
    "get_variant",
    "model_prior",
    "propose",
    "read_records",
    "records_for_run",
    "run_many",
    "run_model",
    "run_seed",
    "write_records",
]
