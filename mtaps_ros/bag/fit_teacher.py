"""Fit the Section 4 teacher model to a recorded teacher (an oracle or a person) by maximum likelihood, and
write it as an oracle_teacher params file: a "human-like oracle" cloned from the recording.

Estimated: the likelihood of giving feedback and its decay over episodes (diminishing returns); what the
teacher rewards (the optimal policy, a left or right preference and the rows it applies to, or nothing:
random); the threshold T (hard or soft, margin, temperature) and the accuracy A, which together give the
p(AE) curve. Also reported: agreement with the optimal policy and self-consistency (same answer to the
same state and action). A person's undone presses (Feedback.retraction) are left out, and Feedback.moves_late
tells timing slips (right for the move on screen at the press) from inaccuracy. The YAML's comments carry
the fit's numbers and the p(AE) curve."""
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from mtaps_ros.bag.session import ABSTAIN, BagError, presence, present_during
from mtaps_ros.credit import standing

ACCURACY_GRID = np.linspace(0.0, 1.0, 101)
LIKELIHOOD_GRID = np.linspace(0.0, 1.0, 201)
DECAY_GRID = np.linspace(0.5, 1.0, 501)   # fine: likelihood and decay trade off along a narrow ridge
MARGINS = (0.0, 0.05, 0.1, 0.2, 0.3, 0.5)
TEMPERATURES = (0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
REFINE_ROUNDS = 3     # each round searches a grid five times finer around the best point so far
CHI2_1DF_99 = 6.635   # a decay is kept only when it beats decay = 1 by this likelihood-ratio statistic
AE_BINS = (-np.inf, -1.5, -1.0, -0.5, -0.25, -1e-9, np.inf)


def configure(parser):
    parser.add_argument("bag", type=Path, help="a bag directory or .mcap file")
    parser.add_argument("--teacher", required=True, help="the teacher id to fit (Feedback.teacher_id)")
    parser.add_argument("--out", required=True, type=Path, help="the params YAML to write")
    parser.add_argument("--name", help="node name (section) of the clone in the YAML (default: the teacher id)")


def bernoulli_log_likelihood(p, hits, trials):
    p = np.clip(p, 1e-12, 1 - 1e-12)
    return hits * np.log(p) + (trials - hits) * np.log1p(-p)


def grid_maximum(log_likelihood, grids, rounds=REFINE_ROUNDS):
    """(argmax, max) of log_likelihood(*axes), vectorised over broadcast axes, on the product of 1-D grids,
    then on grids five times finer around the best point, kept inside the first grids' ranges."""
    bounds = [(grid[0], grid[-1]) for grid in grids]
    for round_ in range(rounds + 1):
        axes = np.meshgrid(*grids, indexing="ij")
        values = log_likelihood(*axes)
        best = np.unravel_index(np.argmax(values), values.shape)
        point = [float(axis[best]) for axis in axes]
        grids = [np.unique(np.clip(np.linspace(x - step, x + step, 11), lo, hi))
                 for x, step, (lo, hi) in zip(point, [(g[-1] - g[0]) / max(len(g) - 1, 1) for g in grids], bounds)]
    return point, float(values[best])


def binomial_standard_errors(p, gradients, trials):
    """Standard errors from the expected Fisher information of binomial counts with success probability
    `p` (per cell) whose derivatives by each parameter are `gradients` (parameters x cells)."""
    p = np.clip(p, 1e-12, 1 - 1e-12)
    gradients = np.atleast_2d(gradients)
    information = (gradients * (trials / (p * (1 - p)))) @ gradients.T
    try:
        return np.sqrt(np.clip(np.diag(np.linalg.inv(information)), 0.0, None)).tolist()
    except np.linalg.LinAlgError:
        return [None] * len(gradients)


def fit_likelihood(episodes, judged):
    """MLE of p = likelihood * decay ** episode from per-step 0/1 `judged` at `episodes`; decay stays 1
    unless a likelihood-ratio test at 99% prefers it. Returns (likelihood, decay, standard errors,
    log-likelihood)."""
    unique, index = np.unique(episodes, return_inverse=True)
    trials = np.bincount(index).astype(float)
    hits = np.bincount(index, weights=judged)

    def log_likelihood(likelihood, decay):
        p = likelihood[..., None] * decay[..., None] ** unique
        return bernoulli_log_likelihood(p, hits, trials).sum(axis=-1)

    constant = hits.sum() / trials.sum()
    (likelihood, decay), best = grid_maximum(log_likelihood, [LIKELIHOOD_GRID, DECAY_GRID])
    at_one = float(log_likelihood(np.array(constant), np.array(1.0)))
    if 2 * (best - at_one) < CHI2_1DF_99:
        (error,) = binomial_standard_errors(np.array([constant]), [[1.0]], np.array([trials.sum()]))
        return float(constant), 1.0, {"likelihood": error, "decay": None}, at_one
    p = likelihood * decay ** unique
    errors = binomial_standard_errors(p, [decay ** unique, likelihood * unique * decay ** (unique - 1.0)], trials)
    return likelihood, decay, dict(zip(("likelihood", "decay"), errors)), best


def fit_accuracy(good, positive):
    """MLE of A for P(+1) = A * good + (1 - A) * (1 - good): (A, log-likelihood)."""
    def log_likelihood(accuracy):
        p = accuracy[..., None] * good + (1 - accuracy[..., None]) * (1 - good)
        return bernoulli_log_likelihood(p, positive, 1.0).sum(axis=-1)

    (accuracy,), best = grid_maximum(log_likelihood, [ACCURACY_GRID])
    return accuracy, best


def accuracy_standard_error(good, accuracy):
    (error,) = binomial_standard_errors(accuracy * good + (1 - accuracy) * (1 - good), [2 * good - 1], 1.0)
    return error


def candidate_models(grid):
    """(teacher params without likelihood and accuracy, number of free parameters) for every preset shape
    and threshold the fit considers: simplest first, so that ties go to the simpler model."""
    from mtaps_ros.core.teachers import TeacherParams

    shapes = [(TeacherParams(model="perfect"), 0)]
    for prefer in ("right", "left"):
        shapes.append((TeacherParams(model="biased", prefer=prefer), 1))
        shapes += [(TeacherParams(model="biased", prefer=prefer, rows=tuple(range(k))), 2) for k in range(1, grid.rows)]
    thresholds = [(dict(threshold="hard", margin=m), int(m > 0)) for m in MARGINS]
    thresholds += [(dict(threshold="soft", margin=m, temperature=t), 2) for m in MARGINS for t in TEMPERATURES]
    candidates = [(TeacherParams(model="random"), 0)]
    candidates += [(replace(shape, **threshold), shape_k + threshold_k)
                   for shape, shape_k in shapes for threshold, threshold_k in thresholds]
    return candidates


def fit_judgement(grid, gamma, states, actions, positive):
    """The candidate (shape, threshold, accuracy) with the lowest BIC on the signs of the judged steps (BIC,
    not AIC: a hard threshold is the limit of a soft one, and AIC too often takes the soft one); a
    soft threshold's margin and temperature are then refined off the candidate grid. An accuracy below one
    half on the perfect shape is the adversarial preset with accuracy 1 - A."""
    from mtaps_ros.core.teachers import TeacherModel

    def sign_fit(params):
        return fit_accuracy(TeacherModel(params, grid, gamma).good[states, actions], positive)

    best = None
    for params, free in candidate_models(grid):
        accuracy, log_likelihood = sign_fit(params)
        if params.model == "random":
            accuracy, free = 1.0, -1      # A does not enter a random teacher's likelihood
        bic = (free + 1) * np.log(len(positive)) - 2 * log_likelihood
        if best is None or bic < best[0] - 1e-9:
            best = (bic, replace(params, accuracy=accuracy), log_likelihood)
    bic, params, log_likelihood = best
    if params.threshold == "soft":
        def profile(margins, log_temperatures):
            return np.vectorize(lambda m, t: sign_fit(replace(params, margin=m, temperature=np.exp(t)))[1])(
                margins, log_temperatures)
        (margin, log_temperature), refined = grid_maximum(profile, [
            np.linspace(max(params.margin - 0.05, 0.0), params.margin + 0.05, 11),
            np.log(params.temperature) + np.linspace(-0.7, 0.7, 11)], rounds=1)
        params = replace(params, margin=margin, temperature=float(np.exp(log_temperature)))
        params = replace(params, accuracy=sign_fit(params)[0])
        bic, log_likelihood = bic - 2 * (refined - log_likelihood), refined
    if params.model == "perfect" and params.accuracy < 0.5:
        params = replace(params, model="adversarial", accuracy=1.0 - params.accuracy)
    return params, log_likelihood, bic


def consistency(states, actions, positive):
    """Over (state, action) pairs judged more than once: the mean share of the majority answer."""
    pairs = {}
    for key, sign in zip(zip(states.tolist(), actions.tolist()), positive.tolist()):
        pairs.setdefault(key, []).append(sign)
    repeated = [max(np.mean(signs), 1 - np.mean(signs)) for signs in pairs.values() if len(signs) > 1]
    return float(np.mean(repeated)) if repeated else None


def p_ae_curve(action_evaluation, positive, predicted):
    """Binned over AE(s, a) = Q*(s, a) - max_a Q*(s, .): the observed and the fitted P(+1 | AE)."""
    bins = np.digitize(action_evaluation, AE_BINS[1:-1])
    curve = []
    for index in range(len(AE_BINS) - 1):
        inside = bins == index
        if inside.any():
            curve.append({"ae_from": float(AE_BINS[index]), "ae_to": float(AE_BINS[index + 1]), "n": int(inside.sum()),
                          "observed": float(positive[inside].mean()), "fitted": float(predicted[inside].mean())})
    return curve


def timing(given, transitions, good):
    """Timing told from inaccuracy, with Feedback.moves_late: of the presses whose sign disagrees with the
    fitted model on the credited move, those that agree on the move on screen at the press (moves_late
    Transitions later) are timing slips, the others inaccuracy. `good(state, action)` is P(good) of the
    fitted model."""
    order = {(t.episode, t.step): i for i, t in enumerate(transitions)}
    late = [f for f in given if getattr(f, "moves_late", 0) > 0]
    slips = wrong = 0
    for f in given:
        if (f.value > 0) == (good(f.state, f.action) >= 0.5):
            continue
        index = order.get((f.episode, f.step))
        shown = transitions[index + f.moves_late] if (getattr(f, "moves_late", 0) > 0 and index is not None
                                                      and index + f.moves_late < len(transitions)) else None
        if shown is not None and (f.value > 0) == (good(shown.state, shown.action) >= 0.5):
            slips += 1
        else:
            wrong += 1
    return {"credited_late": len(late), "disagreeing": slips + wrong, "timing_slips": slips, "inaccurate": wrong}


def fit_session(session, teacher_id):
    """The fitted TeacherParams of `teacher_id` in a Session and a report of the fit (plain values)."""
    from mtaps_ros.bag.score import grid_of, optimal_actions
    from mtaps_ros.core.teachers import TeacherModel

    spans = presence(session.events).get(teacher_id)
    given, undone = standing([f for f in session.feedback if f.teacher_id == teacher_id and f.value != ABSTAIN])
    if not given:
        known = sorted({f.teacher_id for f in session.feedback} | set(presence(session.events)))
        raise BagError(f"{session.path}: no feedback from teacher {teacher_id!r} to fit "
                       f"(teachers in this bag: {', '.join(known) or 'none'})")
    grid, true_q, gamma = grid_of(session), session.true_q, session.env_info.gamma
    seen = [t for t in session.transitions if spans is None or present_during(spans, t.episode)]
    if not seen:
        raise BagError(f"{session.path}: no Transition while teacher {teacher_id!r} was present: "
                       f"nothing to measure its likelihood of giving feedback against")
    judged_steps = {(f.episode, f.step) for f in given}
    episodes = np.array([t.episode for t in seen])
    likelihood, decay, errors, likelihood_ll = fit_likelihood(
        episodes, np.array([(t.episode, t.step) in judged_steps for t in seen], dtype=float))
    states = np.array([f.state for f in given])
    actions = np.array([f.action for f in given])
    positive = np.array([f.value > 0 for f in given], dtype=float)
    params, judgement_ll, bic = fit_judgement(grid, gamma, states, actions, positive)
    first, end = spans[0] if spans else (0, None)
    model = TeacherModel(params, grid, gamma)
    errors["accuracy"] = accuracy_standard_error(model.good[states, actions], params.accuracy)
    def rounded(value):
        return round(float(value), 4)
    params = replace(params, likelihood=rounded(likelihood), decay=rounded(decay), accuracy=rounded(params.accuracy),
                     margin=rounded(params.margin), temperature=rounded(params.temperature), join_episode=int(first),
                     leave_episode=-1 if end is None else int(end))
    predicted = TeacherModel(params, grid, gamma).positive_probability[states, actions]
    report = {
        "bag": session.path, "teacher": teacher_id, "steps_present": len(seen), "judged": len(given),
        "agreement_with_optimal": float(np.mean(positive.astype(bool) == optimal_actions(true_q)[states, actions])),
        "consistency": consistency(states, actions, positive),
        "standard_errors": errors, "log_likelihood_giving": likelihood_ll, "log_likelihood_sign": judgement_ll,
        "bic_sign": bic,
        "p_ae": p_ae_curve((true_q - true_q.max(axis=1, keepdims=True))[states, actions], positive, predicted),
        "truncated": session.cut, "undone": undone,
        "timing": timing(given, session.transitions, lambda state, action: model.good[state, action]),
    }
    return params, report


def params_document(params, name):
    """The oracle_teacher params file: {name: {ros__parameters: ...}}, keys of core/params.py's teacher
    group only, and no empty or null entries (rcl's YAML parser cannot type them)."""
    from dataclasses import asdict

    unused = set()
    if params.model != "biased":
        unused |= {"prefer", "rows"}
    if params.threshold != "soft":
        unused.add("temperature")
    values = {key: (list(value) if isinstance(value, tuple) else value) for key, value in asdict(params).items()
              if value is not None and key not in unused}
    return {name: {"ros__parameters": values}}


def report_comments(report):
    lines = [f"Fitted by `mtaps fit-teacher` from {report['bag']}, teacher {report['teacher']}:",
             f"{report['judged']} feedbacks on {report['steps_present']} steps present; "
             f"agreement with the optimal policy {report['agreement_with_optimal']:.3f}, "
             f"consistency {report['consistency'] if report['consistency'] is None else round(report['consistency'], 3)}",
             "standard errors: " + ", ".join(f"{key} {value:.3g}" for key, value in report["standard_errors"].items()
                                             if value is not None),
             f"log-likelihood: giving {report['log_likelihood_giving']:.2f}, sign {report['log_likelihood_sign']:.2f} "
             f"(BIC {report['bic_sign']:.2f})",
             f"undone presses (left out): {report['undone']}; credited to an earlier move than the one on screen: "
             f"{report['timing']['credited_late']}; of the {report['timing']['disagreeing']} that disagree with the "
             f"fitted model, {report['timing']['timing_slips']} agree on the move on screen (timing), "
             f"{report['timing']['inaccurate']} on neither (inaccuracy)",
             "p(AE) curve, AE = Q*(s,a) - max Q*(s,.): bin, n, observed P(+1), fitted P(+1)"]
    lines += [f"  [{row['ae_from']:g}, {row['ae_to']:g}): n={row['n']}, observed {row['observed']:.3f}, "
              f"fitted {row['fitted']:.3f}" for row in report["p_ae"]]
    if report["truncated"]:
        lines.append(f"bag {report['truncated']}")
    return "".join(f"# {line}\n" for line in lines)


def run(args):
    import yaml

    from mtaps_ros.bag.session import load_session

    try:
        params, report = fit_session(load_session(args.bag), args.teacher)
    except BagError as error:
        print(f"mtaps fit-teacher: {error}", file=sys.stderr)
        return 2
    document = params_document(params, args.name or args.teacher)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(report_comments(report) + yaml.safe_dump(document, sort_keys=False))
    print(report_comments(report), end="")
    print(yaml.safe_dump(document, sort_keys=False, default_flow_style=None), end="")
    print(f"wrote {args.out}")
    return 0
