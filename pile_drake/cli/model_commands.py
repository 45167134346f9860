"""``pile-drake collect``, ``fit``, ``train``, ``evaluate`` and ``inspect``: commands that
make datasets and foresight models and measure them."""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

from ..util import interrupts
from ..util.files import format_path, sibling_path
from ..util.resources import check_memory, collection_memory, least_squares_memory
from .checks import Interrupted, check_model_sidecar, check_outputs, reject, write_result_json
from .loop_commands import executor_from_args


def cmd_collect(args) -> int:
    from ..data.collect import CollectConfig
    from ..data.dataset import PushDataset, collect
    from ..scenario import collection_engine

    config = CollectConfig(
        kind=args.kind,
        samples=args.samples,
        seed=args.seed,
        resolution=args.resolution,
        chunk=args.chunk,
        plant=args.plant,
    )
    physics_class = collection_engine(config)
    if args.carrots:
        lo, _, hi = args.carrots.partition("-")
        try:
            config.carrots_min, config.carrots_max = int(lo), int(hi or lo)
        except ValueError:
            raise ValueError(
                f"--carrots: cannot read {args.carrots!r}; write a piece count range such as 30-200"
            ) from None
        if config.carrots_min > config.carrots_max:
            raise ValueError(f"--carrots {args.carrots}: the smaller piece count comes first, e.g. 30-200")
        config.validate()
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise ValueError(f"--out: {args.out!r} is a file, not a dataset (a zarr store is a folder)")
    check_outputs(args, folders=("out",))
    check_memory(
        collection_memory(config.resolution, config.chunk, args.workers),
        f"collecting {config.resolution}x{config.resolution} pairs with {args.workers} workers",
        "choose a smaller --resolution or fewer --workers",
    )
    with interrupts.keep_finished(
        lambda: Interrupted(
            f"{_written_chunks(args.out)} of {config.chunks} chunks of {args.out} are written and kept; rerun the "
            "same command to collect the rest"
        )
    ):
        path = collect(
            config,
            args.out,
            workers=args.workers,
            progress=not args.no_progress,
            executor=executor_from_args(args),
            physics_class=physics_class,
        )
    data = PushDataset(path)
    print(
        f"{args.out}: {len(data)} {config.kind} pairs at {config.resolution}x{config.resolution}"
        f"{'' if data.complete else ' (incomplete)'}"
    )
    return 0


def _written_chunks(path) -> int:
    """How many chunks of the store at ``path`` are flagged written (0 if none can be read)."""
    from ..data.dataset import PushDataset

    try:
        return PushDataset(path).chunks_written
    except (ValueError, FileNotFoundError):
        return 0


def _read_store(args, name: str):
    """The dataset of flag ``--name``, to read whole (:func:`~pile_drake.data.dataset.open_dataset`);
    with ``--partial``, one line saying how much of a partial one is used."""
    from ..data.dataset import open_dataset

    path = getattr(args, name)
    data = open_dataset(path, partial=args.partial)
    if not data.complete:
        print(f"pile-drake: --{name} {path} is partial: using {data.extent()}", file=sys.stderr)
    return data


def cmd_fit(args) -> int:
    from ..foresight.switched_linear.fit import fit_switched_linear

    if args.support == "local" and args.method != "nnls":
        raise ValueError(f"--support local is implemented for --method nnls only, not {args.method}")
    if args.method != "nnls" and (args.workers > 1 or args.ray_address):
        raise ValueError(
            f"--{'workers' if args.workers > 1 else 'ray-address'} does not apply to --method "
            f"{args.method} (only the nnls fit splits its rows over workers)"
        )
    check_outputs(args, files=("out",))
    check_model_sidecar(sibling_path(args.out, ".npz", ".json"), "switched-linear")
    data = _read_store(args, "data")
    test = _read_store(args, "test") if args.test else None
    if test is not None and test.resolution != data.resolution:
        raise ValueError(f"--test is {test.resolution}x{test.resolution}, --data {data.resolution}x{data.resolution}")
    n = data.resolution
    per_bin = -(-len(data) // len(data.config.action_grid.lengths))
    check_memory(
        least_squares_memory(per_bin, n, args.method), f"an {args.method} fit at {n}x{n}", "fit at a lower resolution"
    )
    arrays = data.arrays()
    test_arrays = test.arrays() if test is not None else None
    support = args.support or ("local" if args.method == "nnls" else "full")
    print(
        f"fitting {args.method} ({support} support) switched-linear model on {len(arrays['action'])} pairs of {args.data}"
    )
    with interrupts.keep_finished(
        lambda: Interrupted(
            f"before the fit finished; nothing was written to {args.out} (a model with bins missing would predict "
            "wrongly): rerun the same command"
        )
    ):
        model = fit_switched_linear(
            arrays,
            data.config.action_grid.lengths,
            args.method,
            data.config.pile.board,
            workers=args.workers,
            progress=not args.no_progress,
            training_set=f"{Path(args.data).name} (kind {data.config.kind}, seed {data.config.seed})",
            support=support,
            executor=executor_from_args(args),
            bar_width=data.config.pile.bar_width,
        )
        if test_arrays is not None:
            from ..foresight.evaluation import prediction_errors, summarize

            model.metadata["test"] = {"set": Path(args.test).name, **summarize(prediction_errors(model, test_arrays))}
    npz, sidecar = model.save(args.out)
    print(f"wrote {npz} and {sidecar} ({model.metadata['fit_seconds']:.1f} s of fitting)")
    return 0


def _load_models(names, resolution, board):
    from ..foresight import make_model

    if "oracle" in names:
        raise ValueError("the oracle needs the true pile, not a test image: it cannot be evaluated on a dataset")
    return {name: make_model(name, board=board, resolution=resolution) for name in names}


def cmd_evaluate(args) -> int:
    from ..foresight.evaluation import lstsq_comparison, prediction_errors, summarize

    if args.what == "prediction":
        reject(args, ("data", "length", "train", "test_pairs", "seed", "plot"), "to evaluate prediction (lstsq only)")
        if args.workers > 1:
            raise ValueError("--workers does not apply to evaluate prediction (lstsq only)")
        if not args.test:
            raise ValueError("evaluate prediction needs --test (a random-action dataset)")
        check_outputs(args, files=("json",))
        test = _read_store(args, "test")
        arrays = test.arrays()
        models = _load_models(
            [m.strip() for m in (args.models or "identity,linear").split(",") if m.strip()],
            test.resolution,
            test.config.pile.board,
        )
        result = {"n": int(len(arrays["action"])), "test": str(args.test), "models": {}}
        for name, model in models.items():
            result["models"][name] = {k: v for k, v in summarize(prediction_errors(model, arrays)).items() if k != "n"}
        print(f"{'model':>10} {'mean ||.||_F':>13} {'std':>8}   ({result['n']} pairs of {args.test})")
        for name, r in result["models"].items():
            print(f"{name:>10} {r['mean_frobenius']:>13.4f} {r['std_frobenius']:>8.4f}")
    else:
        from ..foresight.switched_linear.lstsq import METHODS
        from ..visualization.figures import save_lstsq_chart

        reject(args, ("models", "test"), "to evaluate lstsq (prediction only)")
        if not args.data:
            raise ValueError("evaluate lstsq needs --data (a push-frame dataset)")
        check_outputs(args, files=("json", "plot"))
        train, test_pairs, seed = args.train or 800, args.test_pairs or 200, args.seed or 0
        data = _read_store(args, "data")
        lengths = data.config.action_grid.lengths
        length = lengths[len(lengths) // 2] if args.length is None else args.length
        n = data.resolution
        for method in METHODS:
            check_memory(
                least_squares_memory(train, n, method), f"the {method} fit at {n}x{n}", "compare at a lower resolution"
            )
        result = lstsq_comparison(
            data.arrays(),
            length,
            data.config.pile.board,
            train,
            test_pairs,
            seed=seed,
            workers=args.workers,
            progress=not args.no_progress,
        )
        print(f"least squares, push length {length} m, {train}/{test_pairs} split")
        print(f"{'method':>9} {'test mean':>10} {'test std':>9} {'train rms':>10} {'KKT res.':>9} {'fit (s)':>8}")
        for name, r in result["results"].items():
            print(
                f"{name:>9} {r['mean_frobenius']:>10.4f} {r['std_frobenius']:>9.4f} {r.get('train_frobenius', float('nan')):>10.4f} "
                f"{r.get('kkt_residual', float('nan')):>9.1e} {r.get('fit_seconds', 0.0):>8.1f}"
            )
        if args.plot:
            save_lstsq_chart(result, args.plot)
            print(f"wrote {args.plot}")
    if args.json:
        write_result_json(args.json, result)
    return 0


def cmd_inspect(args) -> int:
    from ..foresight.registry import shipped_model_path
    from ..foresight.switched_linear.model import SwitchedLinearModel
    from ..pile.params import PileParams
    from ..visualization.figures import save_kernel_figure

    check_outputs(args, folders=("out",))
    model = SwitchedLinearModel.load(args.model_path or shipped_model_path("linear"))
    out = Path(args.out)
    if args.bin is not None and args.bin >= len(model.lengths):
        raise ValueError(
            f"--bin {args.bin}: the model has {len(model.lengths)} push-length bins (0 to {len(model.lengths) - 1})"
        )
    bins = range(len(model.lengths)) if args.bin is None else [args.bin]
    for b in bins:
        path = out / f"kernels_l{model.lengths[b]:.2f}.png"
        save_kernel_figure(model, path, PileParams().bar_width, b)
        print(f"wrote {path}")
    return 0


# What a training checkpoint's settings are called on the command line.
TRAIN_FLAGS = {
    "epochs": "--epochs",
    "restarts": "--restarts",
    "lr": "--lr",
    "step": "--step",
    "batch_size": "--batch-size",
    "seed": "--seed",
    "data_sha256": "the data (--data, --max-samples)",
    "network_sha256": "the network (another resolution or architecture)",
}


@contextlib.contextmanager
def settings_named_by_flags():
    """A resumed ``train`` whose checkpoint has other settings: one line naming the flags
    that differ, their values then and now, and how to start afresh."""
    from ..foresight.dvf_training import SettingsMismatch

    try:
        yield
    except SettingsMismatch as err:
        told = []
        for name, old, new in err.differences:
            if name.endswith("_sha256"):
                told.append(f"{TRAIN_FLAGS[name]} differs")
            elif name in TRAIN_FLAGS:
                told.append(f"{TRAIN_FLAGS[name]} was {old}, now {new}")
        raise ValueError(
            f"{str(err.checkpoint)!r} holds a training run with other settings ({'; '.join(told)}): "
            f"give the same flags to resume it, or another --out (or delete {str(err.checkpoint)!r}) to train afresh"
        ) from None


def cmd_train(args) -> int:
    check_outputs(args, files=("out",))
    data = _read_store(args, "data")
    if args.kind == "dvf-affine":
        check_model_sidecar(format_path(args.out, ".json"), args.kind)
        out = Path(args.out)
        for b in range(len(data.config.action_grid.lengths)):
            check_model_sidecar(out.parent / f"{out.name}_bin{b}.json", args.kind, network_of_bin=True)
    else:
        check_model_sidecar(sibling_path(args.out, ".safetensors", ".json"), args.kind)
    if data.resolution % 8:
        raise ValueError(
            f"--data is {data.resolution}x{data.resolution}; the DVF networks need a resolution divisible by 8"
        )
    # torch only once the input is known good: bad input is refused at once
    from ..foresight.dvf_training import train_dvf
    from ..visualization.figures import save_training_curves

    arrays = data.arrays()
    if args.max_samples:
        arrays = {k: v[: args.max_samples] for k, v in arrays.items()}
    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
    with (
        interrupts.keep_finished(
            lambda: Interrupted(f"the finished epochs are kept in {args.out}.ckpt/; rerun the same command to resume")
        ),
        settings_named_by_flags(),
    ):
        meta = train_dvf(
            args.kind,
            arrays,
            data.config.action_grid.lengths,
            data.config.pile.board,
            args.out,
            epochs=args.epochs,
            restarts=args.restarts,
            lr=args.lr,
            step=args.step,
            batch_size=args.batch_size,
            seed=args.seed,
            progress=not args.no_progress,
            half=args.half,
        )
    curves = Path(args.out).parent / f"{Path(args.out).name}_training.png"
    histories = meta.get("histories") or [meta["history"]]
    save_training_curves(histories, curves, title=f"{args.kind}: {meta['training_pairs']} pairs")
    out = Path(args.out)
    if args.kind == "dvf-affine":
        files = (
            f"{format_path(out, '.json')} and its {len(meta['bins'])} networks {out.name}_bin0..{len(meta['bins']) - 1}"
        )
    else:
        files = f"{format_path(out, '.safetensors')} and {sibling_path(out, '.safetensors', '.json')}"
    print(f"wrote {files} and {curves}")
    return 0
