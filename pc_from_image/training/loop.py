"""The training loop: ``train(cfg)`` runs one stage (docs/training.md), alone or under torchrun.

Order of one run: join the torchrun job (if any) -> build the network from preset + overrides ->
start it from ``init_from`` (matching sub-networks) or continue ``OUT/last.pt`` (``resume``) ->
Adam on the stage's parameters -> steps over a seeded, resumable data order -> validation on the
``val`` split every ``eval_every`` steps (best.pt keeps the lowest score) -> last.pt every
``checkpoint_every_s`` seconds and at the end. Only rank 0 writes files.

``Trainer`` is that run as a class: `pcfi finetune` (training/finetune.py) is a subclass that
overrides its hooks, and benchmarks drive its steps. The helpers live beside it: batches.py (data
order, device moves), schedule.py (learning rate), precision.py (autocast), init_from.py
(--init-from), run_folder.py (file names, log.jsonl), progress.py (the progress bar).

Determinism: the data order of epoch e is DistributedSampler(seed, epoch e), and a resumed run
skips the batches already done in its epoch, so (with the same thread count) N + M steps
resumed equal N + M steps in one go.
"""

from __future__ import annotations

import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import torch
from torch import nn
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data import DataLoader, Dataset, DistributedSampler, Subset

from pc_from_image.config import ModelConfig
from pc_from_image.losses.joint import LossWeights
from pc_from_image.models.build import MODELS

# Re-exported: callers (evaluation, experiments/, tests) import these from here.
from pc_from_image.training.batches import DataLoadError, batch_len, epoch_batches, evenly_spaced, to_device, worker_error_line  # noqa: F401
from pc_from_image.training.checkpoint import (
    CheckpointError,
    build_model,
    check_model_config,
    load_checkpoint,
    load_components,
    load_state,
    save_checkpoint,
    to_cpu,
)
from pc_from_image.training.config import TrainConfig
from pc_from_image.training.distributed import DistContext, all_reduce_sum, barrier, setup_distributed, teardown
from pc_from_image.training.init_from import InitSource, check_init_from, choose_init_sources
from pc_from_image.training.precision import as_float32, autocast
from pc_from_image.training.progress import Progress
from pc_from_image.training.rng import capture_rng, restore_rng, seed_everything
from pc_from_image.training.run_config import RunConfig
from pc_from_image.training.run_folder import BEST, CONFIG, LAST, LOG, JsonlLog, write_config  # noqa: F401  (LOG: the run folder's names, importable from here)
from pc_from_image.training.samples import PRELOAD, labelled_samples, stored_points  # noqa: F401  (labelled_samples: finetune imports it from here)
from pc_from_image.training.schedule import learning_rate
from pc_from_image.training.stages import (
    StageForward,
    model_config_for,
    model_kind,
    score_name,
    set_mode,
    set_trainable,
    stage_loss,
    stage_weights,
    trained_components,
)


@dataclass
class TrainResult:
    """What a finished ``train`` call leaves behind (on every rank)."""

    step: int  # the step the run stopped at
    out: Path  # the run folder
    model: nn.Module  # the trained network (not the DDP wrapper), on the training device
    metrics: dict[str, Any] = field(default_factory=dict)  # last train losses, last val metrics, best
    rank: int = 0  # this process's rank (0 = the one that wrote the files)
    world_size: int = 1  # processes in the job
    stopped: str | None = None  # why the run ended before cfg.steps (max_minutes, SIGTERM); None = it reached them

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def train(cfg: TrainConfig, console=None, clock: Callable[[], float] = time.monotonic) -> TrainResult:
    """Run one training stage as ``cfg`` says; see the module docstring. Returns on every rank.

    clock: seconds for the --max-minutes budget and the checkpoint interval (tests inject one).
    """
    cfg.validate()
    ctx = setup_distributed(cfg.device)
    try:
        result = Trainer(cfg, ctx, console, clock).run()
        # Leave together: a rank that tears gloo down while rank 0 still writes files aborts.
        barrier(ctx)
        return result
    finally:
        teardown(ctx)


class Trainer:
    """One training run of ``cfg`` in process ``ctx`` (the module docstring's order); ``run()`` does it all.

    Lifecycle: ``build()`` (network, optimizer, resume / init_from), ``load_data()`` (train and val
    sets, sampler), then ``run()``: the steps (``train_step``), validation (``evaluate``) and the
    checkpoints. ``run()`` calls the first two itself; a benchmark or test may call them and drive
    ``train_step`` over ``loader(...)`` batches on its own.

    Hooks a subclass overrides (training/finetune.py does all of them):
        model_config()           the ModelConfig to build (default: preset + overrides + the stage's rules)
        init_sources()           the checkpoints a new run starts from, read and matched -> [InitSource]
                                 (default: every --init-from path, init_from.check_init_from)
        loss_weights()           the LossWeights the run minimises (default: the stage row's, the preset's
                                 settings and cfg.loss_weights)
        trained_components()     sub-networks the optimizer updates ("" = all; default: the stage row's)
        set_train_mode(training) train / eval mode of the network's parts
        validate_at_start()      whether a new run scores its starting weights before step 1
        load_data()              self.train_set, val_set, val_count, sampler, batches_per_epoch
        training_loss(batch)     the loss one step minimises (default: loss_of(batch, self.weights))
        payload(metrics)         the checkpoint dict (training.checkpoint's format)

    ``stage`` (from __init__ on) is the row of training/stage_table.py the run trains: the class's
    STAGE when it sets one (FinetuneTrainer: "finetune"), else cfg.stage (TrainConfig). Everything
    else the loop reads from cfg is a training.run_config.RunConfig field; the default hooks read
    TrainConfig's own fields (preset, init_from, categories, ...), so a subclass for another config
    overrides those hooks.

    Attributes after build(): model, model_cfg, kind, weights (LossWeights), params, optimizer,
    scaler, step, best, resumed (the last.pt dict or None), forward / ddp (the module stepped).
    cfg: a TrainConfig, or another RunConfig with the hooks that read it (FinetuneConfig). clock:
    seconds for the --max-minutes budget and the checkpoint interval (tests inject one).
    """

    STAGE: str | None = None  # the stage this class always trains; None = cfg.stage

    def __init__(self, cfg: RunConfig, ctx: DistContext, console=None, clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self.cfg = cfg
        self.stage: str = self.STAGE or cfg.stage
        self.ctx = ctx
        self.console = console
        self.out = Path(cfg.out)
        self.device = ctx.device
        self.use_amp = bool(cfg.amp)

    # --- set-up ---------------------------------------------------------------------------------

    def _resume_checkpoint(self) -> dict[str, Any] | None:
        last = self.out / LAST
        if self.cfg.resume:
            if not last.is_file():
                raise CheckpointError(last, "--resume was given but the run folder has no last.pt", "drop --resume to start a new run")
            return load_checkpoint(last, map_location="cpu")
        if last.exists():
            raise ValueError(f"{self.out} already holds a run ({LAST}); pass --resume to continue it or choose another --out")
        return None

    def model_config(self) -> ModelConfig:
        """Hook: the network to build (a subclass may take it from a checkpoint; self.resumed is set)."""
        return model_config_for(self.cfg)

    def set_train_mode(self, training: bool) -> None:
        """Hook: train mode on the trained components only, eval mode on the rest (stages.set_mode)."""
        set_mode(self.model, self.stage, training, self.trained_components())

    def validate_at_start(self) -> bool:
        """Hook: whether a new run scores its starting weights on the val items before the first step."""
        return False

    def build(self) -> None:
        """The network (fresh, from --init-from or from last.pt), its optimizer and the step to start at."""
        cfg = self.cfg
        self.resumed = self._resume_checkpoint()
        self.model_cfg = self.model_config()
        self.kind = model_kind(self.stage)
        self.weights: LossWeights = self.loss_weights()
        inits = self.init_sources() if self.resumed is None else []
        seed_everything(cfg.seed)
        self.model = build_model(self.kind, self.model_cfg)
        self.init_report: dict[str, Any] | list[dict[str, Any]] = {}
        if self.resumed is not None:
            path = self.out / LAST
            if self.resumed["stage"] != self.stage or self.resumed["model_kind"] != self.kind:
                raise CheckpointError(
                    path, f"the run in this folder is stage {self.resumed['stage']!r}, not {self.stage!r}", f"resume with --stage {self.resumed['stage']}"
                )
            check_model_config(self.resumed, self.model_cfg, path, "this run")
            load_state(self.model, self.resumed["model"], path)
        elif inits:
            takes = choose_init_sources(inits)
            loaded = {c for take in takes for c in take}
            # A component this network builds no weight for (an offset head that is off) is neither loaded nor fresh.
            owner = MODELS[self.kind].owner
            built = {owner(k) for k in self.model.state_dict()}
            reports = []
            for source, take in zip(inits, takes):
                if take:
                    load_components(self.model, source.ckpt, take, source.path)
                fresh = sorted((set(source.misfits) | set(source.fits)) - loaded)
                reports.append({"path": str(source.path), "stage": source.ckpt["stage"], "step": int(source.ckpt["step"]),
                                "loaded": [c for c in take if c in built], "fresh": [c for c in fresh if c in built]})
            self.init_report = reports[0] if len(reports) == 1 else reports
        self.model.to(self.device)
        self.params = set_trainable(self.model, self.stage, self.trained_components())
        self.optimizer = torch.optim.Adam(self.params, lr=cfg.lr)
        self.scaler = torch.amp.GradScaler("cuda", enabled=self.use_amp and self.device.type == "cuda")
        self.step = 0
        self.best: dict[str, Any] = {"score": None, "step": None}
        if self.resumed is not None:
            path = self.out / LAST
            try:
                self.optimizer.load_state_dict(self.resumed["optimizer"])
            except (ValueError, KeyError, RuntimeError) as exc:
                raise CheckpointError(path, f"optimizer state does not fit ({exc})", "the checkpoint is from another version; retrain") from None
            if self.resumed.get("scaler") and self.scaler.is_enabled():
                self.scaler.load_state_dict(self.resumed["scaler"])
            self.step = int(self.resumed["step"])
            metrics = self.resumed.get("metrics") or {}
            self.best = dict(metrics.get("best") or self.best)
        self.forward = StageForward(self.model, self.stage)
        self.ddp: nn.Module = self.forward
        if self.ctx.distributed:
            ids = [self.device.index] if self.device.type == "cuda" else None
            # static_graph: the set of parameters that get gradients is the same every step, even when
            # a zero loss weight leaves a head unused.
            self.ddp = DistributedDataParallel(self.forward, device_ids=ids, static_graph=True)

    def trained_components(self) -> tuple[str, ...]:
        """Hook: sub-networks the optimizer updates ("" = all): the stage row's."""
        return trained_components(self.stage)

    def loss_weights(self) -> LossWeights:
        """Hook: the loss weights of the run: the stage row's defaults, the preset's settings, cfg.loss_weights."""
        return stage_weights(self.stage, self.model_cfg, self.cfg.loss_weights, self.cfg.preset)

    def init_sources(self) -> list[InitSource]:
        """Hook: the --init-from checkpoints (cfg.init_from: one path or a list), each read and matched
        against the network to build (self.kind, self.model_cfg are set)."""
        init_from = self.cfg.init_from
        paths = [init_from] if isinstance(init_from, str) else list(init_from or [])
        return [check_init_from(Path(p), self.kind, self.model_cfg) for p in paths]

    def load_data(self) -> None:
        """Hook: the train set, the picked val items (this rank's share), the sampler and
        batches_per_epoch; ValueError when the train split has no full batch."""
        cfg = self.cfg
        cats = list(cfg.categories) or None
        preload = PRELOAD[cfg.preload]
        if cfg.completion_cache:
            self.train_set, val_set = self._cached_completion_sets()
        else:
            self.train_set = labelled_samples(cfg.data_spec(), "train", self.model_cfg, self.weights, cats, preload, cfg.gt_points, cfg.mirror, cfg.color_jitter)
            val_set = labelled_samples(cfg.data_spec(), "val", self.model_cfg, self.weights, cats, preload, cfg.gt_points)
        picked = evenly_spaced(len(val_set), cfg.val_items)
        self.val_count = len(picked)
        self.val_set = Subset(val_set, picked[self.ctx.rank :: self.ctx.world_size])
        self.sampler = DistributedSampler(
            self.train_set, num_replicas=self.ctx.world_size, rank=self.ctx.rank, shuffle=True, seed=cfg.seed, drop_last=True
        )
        self.batches_per_epoch = len(self.sampler) // cfg.batch_size
        if self.batches_per_epoch == 0:
            raise ValueError(
                f"the train split of {cfg.data} has {len(self.train_set)} views ({len(self.sampler)} per process), "
                f"fewer than --batch-size {cfg.batch_size}; lower the batch size or render more objects"
            )

    def _cached_completion_sets(self) -> tuple[Dataset, Dataset]:
        """Train and val splits of the completion cache, built first where missing (rank 0 builds)."""
        from pc_from_image.training import completion_cache as cc

        cfg = self.cfg
        if cfg.categories:
            raise ValueError("completion_cache holds every category; drop --categories or train without the cache")
        root = Path(cfg.completion_cache)
        sets = []
        for split, per_object in (("train", cfg.cache_views), ("val", 1)):
            spec = cc.CacheSpec(
                data=str(cfg.data_root()), split=split, grid_k=self.model_cfg.completion.grid_k, views_per_object=per_object,
                target_points=min(stored_points(cfg.data_root()), cc.TARGET_POINTS), points=cfg.gt_points,
                max_encoded_points=self.model_cfg.completion.max_encoded_points, input_size=self.model_cfg.depth.input_size,
                depth_from=str(cfg.cache_depth_from),
            )
            folder = root / split
            if self.ctx.is_main and not cc.is_complete(folder, spec):
                if self.ctx.is_main:
                    print(f"building the completion cache {folder} (resumable)", flush=True)
                cc.build_split(spec, folder, self.model_cfg)
            barrier(self.ctx)
            w = self.weights
            sets.append(cc.CachedCompletionSamples(folder, w.confidence_target, w.confidence_sigma))
        return sets[0], sets[1]

    def loader(self, dataset: Dataset, batch_sampler: list[list[int]], epoch: int) -> DataLoader:
        """A DataLoader over ``batch_sampler``'s index batches of ``dataset``, seeded by the run and the epoch."""
        cfg = self.cfg
        # A private generator: creating a loader must not consume the global RNG (resume = same stream).
        gen = torch.Generator().manual_seed(cfg.seed * 100003 + epoch)
        return DataLoader(
            dataset,
            batch_sampler=batch_sampler,
            num_workers=cfg.num_workers,
            generator=gen,
            pin_memory=self.device.type == "cuda",
        )

    # --- files ----------------------------------------------------------------------------------

    def payload(self, metrics: dict[str, Any]) -> dict[str, Any]:
        """Hook: the checkpoint dict of the current state (training.checkpoint's format)."""
        return {
            "model_kind": self.kind,
            "stage": self.stage,
            "config": {"model": self.model_cfg.to_dict(), "train": self.cfg.to_dict()},
            "preprocessing": self.model_cfg.preprocessing(),
            "model": to_cpu(self.model.state_dict()),
            "optimizer": to_cpu(self.optimizer.state_dict()),
            "scaler": self.scaler.state_dict() if self.scaler.is_enabled() else None,
            "step": self.step,
            "rng": capture_rng(),
            "metrics": metrics,
            "world_size": self.ctx.world_size,
            "train_seconds": self.train_seconds(),
        }

    def _save(self, name: str, metrics: dict[str, Any]) -> None:
        if self.ctx.is_main:
            save_checkpoint(self.out / name, self.payload(metrics))
            self.log.write({"event": "checkpoint", "step": self.step, "file": name})

    # --- evaluation -----------------------------------------------------------------------------

    @torch.no_grad()
    def evaluate(self) -> dict[str, float] | None:
        """Mean losses over the (picked) val items, reduced over ranks; None when the split is empty."""
        if self.val_count == 0:
            return None
        cfg = self.cfg
        self.set_train_mode(False)
        sums: dict[str, float] = {}
        n = 0
        if len(self.val_set):
            order = list(range(len(self.val_set)))
            batches = [order[i : i + cfg.batch_size] for i in range(0, len(order), cfg.batch_size)]
            for batch in self.loader(self.val_set, batches, 0):
                batch = to_device(batch, self.device)
                with autocast(self.device, self.use_amp):
                    outputs = self.forward(batch)
                total, parts = stage_loss(as_float32(outputs), batch, self.weights)
                b = batch_len(batch)
                for k, v in {"total": total.detach(), **parts}.items():
                    sums[k] = sums.get(k, 0.0) + float(v) * b
                n += b
        names = ["total", *[k for k in self._term_names()]]
        vec = torch.tensor([sums.get(k, 0.0) for k in names] + [float(n)], dtype=torch.float64)
        if self.ctx.distributed and self.device.type == "cuda":
            vec = all_reduce_sum(vec.to(self.device), self.ctx).cpu()
        else:
            vec = all_reduce_sum(vec, self.ctx)
        count = float(vec[-1])
        return {k: float(vec[i]) / count for i, k in enumerate(names)}

    def _term_names(self) -> list[str]:
        w = self.weights
        return w.active_terms()

    # --- the loop -------------------------------------------------------------------------------

    def loss_of(self, batch: dict[str, Any], weights: LossWeights) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """(total, {term: detached value}) of ``batch`` under ``weights``: the (DDP) forward, then stage_loss."""
        with autocast(self.device, self.use_amp):
            outputs = self.ddp(batch)
        return stage_loss(as_float32(outputs), batch, weights)

    def training_loss(self, batch: dict[str, Any]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Hook: the loss one training step minimises, the network in training mode."""
        return self.loss_of(batch, self.weights)

    def train_step(self, batch: dict[str, Any]) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """One optimizer update on one batch (already on the device); returns (total, parts)."""
        cfg = self.cfg
        lr = learning_rate(cfg, self.step)
        for group in self.optimizer.param_groups:
            group["lr"] = lr
        self.set_train_mode(True)
        total, parts = self.training_loss(batch)
        if not bool(torch.isfinite(total)):
            raise FloatingPointError(
                f"non-finite loss at step {self.step}: " + ", ".join(f"{k}={float(v):.4g}" for k, v in parts.items())
            )
        self.optimizer.zero_grad(set_to_none=True)
        self.scaler.scale(total).backward()
        if cfg.grad_clip:
            self.scaler.unscale_(self.optimizer)
            torch.nn.utils.clip_grad_norm_(self.params, cfg.grad_clip)
        self.scaler.step(self.optimizer)
        self.scaler.update()
        self.step += 1
        return total.detach(), parts

    def run(self) -> TrainResult:
        """Build, load the data, train to cfg.steps (or the time budget / SIGTERM), validate, save."""
        cfg, ctx = self.cfg, self.ctx
        if ctx.is_main:
            self.out.mkdir(parents=True, exist_ok=True)
        self.build()
        self.load_data()
        self.log = JsonlLog(self.out / LOG, ctx.is_main)
        if self.resumed is not None:
            restore_rng(self.resumed["rng"])
        if ctx.is_main:
            write_config(self.out / CONFIG, {"train": cfg.to_dict(), "model": self.model_cfg.to_dict(), "loss_weights": self.weights.to_dict()})
        n_total = sum(p.numel() for p in self.model.parameters())
        self.log.write({
            "event": "resume" if self.resumed is not None else "start",
            "step": self.step,
            "stage": self.stage,
            "world_size": ctx.world_size,
            "device": str(self.device),
            "amp": self.use_amp,
            "parameters": n_total,
            "trained_parameters": sum(p.numel() for p in self.params),
            "train_views": len(self.train_set),
            "val_views": self.val_count,
            "loss_weights": self.weights.to_dict(),
            "init_from": self.init_report or None,
        })
        progress = Progress(cfg.progress and ctx.is_main, cfg.steps, self.step, self.console)
        try:
            return self._train(progress)
        except Exception as exc:
            # A DataLoader worker's exception comes back with the worker's traceback in its text.
            line = worker_error_line(exc)
            if line is None:
                raise
            raise DataLoadError(line) from None
        finally:
            progress.stop()  # also on an error: the live display must not outlive the run

    def _train(self, progress: Progress) -> TrainResult:
        """The steps, validations and checkpoints of run(), after the set-up."""
        cfg, ctx = self.cfg, self.ctx
        for report in [self.init_report] if isinstance(self.init_report, dict) and self.init_report else self.init_report or []:
            progress.print(f"init_from {report['path']}: loaded {report['loaded']}, fresh {report['fresh']}")
        stored = (self.resumed or {}).get("metrics") or {}
        train_metrics: dict[str, float] = dict(stored.get("train") or {})
        val_metrics: dict[str, float] | None = stored.get("val")
        window: dict[str, float] = {}
        window_steps = 0
        window_time = 0.0
        last_eval = self.step if self.resumed is not None else -1
        last_save = self.clock()
        self._clock_start = self.clock()
        self._clock_before = float((self.resumed or {}).get("train_seconds", 0.0))
        if self.resumed is None and self.validate_at_start():
            val_metrics = self._validate(train_metrics)
        restore_sigterm = self._stop_on_sigterm()
        try:
            while self.step < cfg.steps and not self._should_stop():
                epoch, done = divmod(self.step, self.batches_per_epoch)
                loader = self.loader(self.train_set, epoch_batches(self.sampler, epoch, cfg.batch_size, done), epoch)
                t0 = time.perf_counter()
                for batch in loader:
                    total, parts = self.train_step(to_device(batch, self.device))
                    values = {"total": float(total), **{k: float(v) for k, v in parts.items()}}
                    for k, v in values.items():
                        window[k] = window.get(k, 0.0) + v
                    window_steps += 1
                    t1 = time.perf_counter()
                    window_time += t1 - t0
                    progress.update(self.step, values)
                    if self.step % cfg.log_every == 0 or self.step == cfg.steps:
                        train_metrics = {k: v / window_steps for k, v in window.items()}
                        self.log.write({
                            "event": "train",
                            "step": self.step,
                            "epoch": epoch,
                            "lr": learning_rate(cfg, self.step - 1),
                            "loss": train_metrics,
                            "samples_per_s": window_steps * cfg.batch_size * ctx.world_size / max(window_time, 1e-9),
                        })
                        window, window_steps, window_time = {}, 0, 0.0
                    if cfg.eval_every and self.step % cfg.eval_every == 0 and self.step < cfg.steps:
                        val_metrics = self._validate(train_metrics)
                        last_eval = self.step
                    if self.clock() - last_save >= cfg.checkpoint_every_s and self.step < cfg.steps:
                        self._save(LAST, self._metrics(train_metrics, val_metrics))
                        last_save = self.clock()
                    if self.step >= cfg.steps:
                        break
                    if self._should_stop():
                        break
                    t0 = time.perf_counter()
        except KeyboardInterrupt:
            if not ctx.distributed and self.step > 0:
                self._save(LAST, self._metrics(train_metrics, val_metrics))
                self.log.write({"event": "interrupted", "step": self.step})
            progress.stop()
            raise
        finally:
            restore_sigterm()
        if self._terminated:
            # Stop now, whole step saved; validation would delay the exit a supervisor is waiting for.
            stopped = f"SIGTERM at step {self.step}; continue with --resume"
        else:
            stopped = f"max_minutes {cfg.max_minutes} reached before step {cfg.steps}" if self.step < cfg.steps else None
            if last_eval != self.step:
                val_metrics = self._validate(train_metrics)
        metrics = self._metrics(train_metrics, val_metrics)
        self._save(LAST, metrics)
        end = {"event": "end", "step": self.step, "best": self.best, "train_seconds": round(self.train_seconds(), 1)}
        if stopped:
            end["stopped"] = stopped
        self.log.write(end)
        progress.stop()
        return TrainResult(self.step, self.out, self.model, metrics, ctx.rank, ctx.world_size, stopped)

    def _stop_on_sigterm(self):
        """SIGTERM (a scheduler, `kill`, a container stop) ends the run after the current step, with
        last.pt saved, instead of losing the steps since the last periodic checkpoint. A second SIGTERM
        kills as usual. Only single-process runs in the main thread: ranks of a torchrun job would stop
        at different steps and hang each other. Returns the function that puts the old handler back."""
        self._terminated = False
        if self.ctx.distributed or threading.current_thread() is not threading.main_thread():
            return lambda: None
        previous = signal.getsignal(signal.SIGTERM)
        if previous is None:  # installed outside Python: the default is the closest we can put back
            previous = signal.SIG_DFL

        def on_sigterm(signum, frame):
            self._terminated = True
            signal.signal(signal.SIGTERM, previous)

        signal.signal(signal.SIGTERM, on_sigterm)
        return lambda: signal.signal(signal.SIGTERM, previous)

    def _should_stop(self) -> bool:
        return self._terminated or self._out_of_time()

    def train_seconds(self) -> float:
        """Wall-clock seconds this run has trained for, including the runs it resumed (set up in run())."""
        return self._clock_before + (self.clock() - self._clock_start)

    def _out_of_time(self) -> bool:
        # Checked between steps so a budgeted run always ends on a whole step, validated and saved.
        return bool(self.cfg.max_minutes) and self.train_seconds() >= self.cfg.max_minutes * 60.0

    def _metrics(self, train_metrics: dict[str, float], val_metrics: dict[str, float] | None) -> dict[str, Any]:
        return {"train": dict(train_metrics), "val": dict(val_metrics) if val_metrics else None, "best": dict(self.best)}

    def _validate(self, train_metrics: dict[str, float]) -> dict[str, float] | None:
        val = self.evaluate()
        if val is None:
            self.log.write({"event": "val", "step": self.step, "skipped": "the val split is empty"})
            return None
        score = val[score_name(self.stage)]
        improved = self.best["score"] is None or score < self.best["score"]
        if improved:
            self.best = {"score": score, "step": self.step, "name": score_name(self.stage)}
        self.log.write({"event": "val", "step": self.step, "metrics": val, "score": score, "best": improved, "items": self.val_count})
        if improved:
            self._save(BEST, self._metrics(train_metrics, val))
        return val
