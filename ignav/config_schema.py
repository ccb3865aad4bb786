"""Typed checks of each app's config, done once where the config is read: one `error:` line per mistake.

A schema is a table of `Rule`s, one per config key (a `*` segment stands for every child of a node):
the type, the bounds or allowed values, whether null is allowed, and what the key means, so the
message names the key, the bad value and the fix. `validate(cfg, SCHEMAS[app])` raises one IgnavError
for the first rule broken; each app calls it first thing in its `main`. A key absent from the config
is skipped (collect is also run from train's config, which lacks collect's own keys); the tests check
that every key of every schema exists in the app's composed config, so a renamed key cannot silently
drop its check. The structured groups' rules (`eval.*`, `data.*`) come from their fields in
`ignav.schema`, where each such setting is stated once; any other new setting gets a row here.
"""

from __future__ import annotations

from ignav.schema import GROUPS, DataConfig, EvalConfig, rules_of
from ignav.schema.fields import check_known
from ignav.schema.rules import Rule, missing_keys, problem, step_inputs_problem, validate


# ---------------------------------------------------------------------------- custom checks
def device_problem(value) -> str | None:
    """A torch device string this machine can use: auto, cpu, cuda or cuda:<index>."""
    name, _, index = str(value).partition(":")
    if name not in ("auto", "cpu", "cuda") or (index and (name != "cuda" or not index.isdigit())):
        return "expected auto | cpu | cuda | cuda:<index>"
    if name == "cuda":
        import torch

        if not torch.cuda.is_available():
            return "CUDA is not available on this machine (torch.cuda.is_available() is False); use device=cpu or device=auto"
        if index and int(index) >= torch.cuda.device_count():
            return f"this machine has {torch.cuda.device_count()} CUDA device(s)"
    return None


def video_format_problem(value) -> str | None:
    """mp4 needs imageio-ffmpeg; checked before any rollout runs."""
    if value == "mp4":
        from ignav.eval.video import mp4_available

        if not mp4_available():
            return "video.format=mp4 needs imageio-ffmpeg (pip install imageio-ffmpeg), or use video.format=gif"
    return None


def _training(cfg) -> bool:
    return bool(cfg.get("train", True))


# ---------------------------------------------------------------------------- the apps' schemas
# The structured groups' rules come from their fields (ignav.schema), stated there once.
EVAL = rules_of(EvalConfig, "eval")
DEVICE = dict(type="str", check=device_problem, what="torch device")


def _below_walls(value) -> str | None:
    """A camera below the GridHouse walls' height (ignav.sim.render.check_camera's bound)."""
    from ignav.sim.scenes import WALL_HEIGHT

    return None if value < WALL_HEIGHT else f"the camera must sit below the walls ({WALL_HEIGHT} m)"


# The simulator (conf/sim/default.yaml), checked before collect, train or evaluate renders a frame.
SIM = (
    Rule("sim.width", "int", ge=1, what="rendered frame width in pixels", example=128),
    Rule("sim.height", "int", ge=1, what="rendered frame height in pixels", example=128),
    Rule("sim.hfov_deg", "float", ge=1, le=170, what="horizontal field of view in degrees",
         example=90.0),
    Rule("sim.camera_height", "float", gt=0, check=_below_walls, what="camera height in metres",
         example=1.25),
    Rule("sim.forward_step", "float", gt=0, what="metres per forward move", example=0.25),
    Rule("sim.turn_deg", "float", gt=0, what="degrees per turn", example=30),
    Rule("sim.success_distance", "float", gt=0, what="metres from the goal a STOP succeeds",
         example=1.0),
    Rule("sim.step_limits.*", "int", ge=1, what="steps before an episode ends", example=100),
)  # fmt: skip

# The dataset spec (conf/data/*.yaml over ignav.schema.data), read by collect and by train (which
# builds missing data).
DATA_SPEC = rules_of(DataConfig, "data")

COLLECT = (
    *DATA_SPEC,
    *SIM,
    Rule("split", "str", choices=("train", "val", "test"), example="train"),
    Rule("shard", "int", ge=0, what="this job's shard index", example=0),
    Rule("num_shards", "int", ge=1, example=1),
    Rule("workers", "int", ge=1, special=("auto",), what="worker processes", example="auto"),
)

FEATURES = (
    *(r for r in DATA_SPEC if r.key == "data.image_size"),  # the stores' frame size
    Rule("split", "str", choices=("train", "val", "test", "all"), example="all"),
    Rule("batch_size", "int", ge=1, what="frames per encoder batch", example=64),
    Rule("device", **DEVICE),
    Rule("progress", "bool", what="a progress bar per store", example=True),
)

TRAIN = (
    *DATA_SPEC,
    *SIM,
    Rule("seed", "int", what="run seed", example=0),
    Rule(
        "trainer.max_epochs",
        "int",
        ge=1,
        nullable=True,
        what="epochs to train; to test a checkpoint without training use train=false ckpt_path=<run>",
        example=20,
        when=_training,
    ),
    Rule("datamodule.batch_size", "int", ge=1, what="windows per batch", example=16),
    Rule("datamodule.context_length", "int", ge=1, what="window length T", example=8),
    Rule("features_batch_size", "int", ge=1, what="frames per encoder batch", example=64),
    Rule("datamodule.num_workers", "int", ge=0, what="DataLoader worker processes", example=0),
    Rule(
        "datamodule.source",
        "str",
        choices=("features", "images"),
        what="cached features, or images encoded on the fly",
        example="features",
    ),
    Rule(
        "datamodule.image_size",
        "int",
        ge=1,
        nullable=True,
        what="with source=images, frames held in memory at this size; null: full-size frames",
        example=64,
    ),
    Rule(
        "encoder.trainable",
        "bool",
        what="train the encoder with the policy, from images (datamodule.source=images)",
        example=False,
    ),
    Rule(
        "datamodule.windows_per_trajectory",
        "int",
        ge=1,
        special=("proportional",),
        what="random training windows per trajectory per epoch; proportional: ceil(steps / T)",
        example=1,
    ),
    Rule(
        "datamodule.bearing_noise_deg",
        "float",
        ge=0,
        what="std (deg) of the goal-bearing error per frame; goal inputs only",
        example=20.0,
    ),
    Rule(
        "datamodule.in_view_probe",
        "str",
        nullable=True,
        what="a probe directory giving goal_in_view's bit per frame; null: the simulator's",
        example="outputs/probe",
    ),
    Rule("model.optimizer.lr", "float", gt=0, what="learning rate", example=5e-4),
    Rule(
        "model.inputs",
        "list",
        check=step_inputs_problem,
        what="per-step extra policy inputs; []: none (the paper's model)",
        example="[goal_pose]",
    ),
    Rule(
        "model.localizer",
        "str",
        nullable=True,
        choices=("geometric", "learned"),
        what="the goal localiser behind a goal_estimate input",
        example="geometric",
    ),
    Rule("model.episode_state", "bool", what="carry a GRU's state over episodes", example=False),
    Rule(
        "model.distance_weight",
        "float",
        ge=0,
        what="weight of the goal-distance head's loss; 0: no head (the paper's model)",
        example=1.0,
    ),
)


EVALUATE = (
    *SIM,
    Rule(
        "num_per_category",
        "int",
        ge=1,
        nullable=True,
        what="episodes per path type x difficulty; null: all",
        example=10,
    ),
    *EVAL,
    Rule("device", **DEVICE),
    Rule("video.num_episodes", "int", ge=0, what="episodes with a video; 0: none", example=4),
    Rule("video.fps", "int", ge=1, example=8),
    Rule(
        "video.format",
        "str",
        choices=("gif", "mp4", "auto"),
        check=video_format_problem,
        example="gif",
    ),
)


def _probability(value) -> str | None:
    """A β in [0, 1] (the probability that the expert acts)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= 1:
        return "every β must be a probability in [0, 1]"
    return None


def _top_ks_problem(value) -> str | None:
    if not value:
        return "give at least one k"
    bad = [k for k in value if isinstance(k, bool) or not isinstance(k, int) or k < 1]
    return f"top-k values are integers >= 1, not {bad[0]!r}" if bad else None


def _beta_schedule_problem(value) -> str | None:
    return next((p for p in map(_probability, value) if p), None) if value else None


DAGGER = (
    *TRAIN,
    Rule("dagger.rounds", "int", ge=0, what="DAgger rounds after round 0", example=3),
    Rule(
        "dagger.beta.start",
        "float",
        ge=0,
        le=1,
        what="β of round 0 (β_r = start x decay^r)",
        example=1.0,
    ),
    Rule("dagger.beta.decay", "float", ge=0, le=1, what="β's decay per round", example=0.5),
    Rule(
        "dagger.beta.schedule",
        "list",
        nullable=True,
        check=_beta_schedule_problem,
        what="one β per round; null: start x decay^r",
        example="[0.5,0.25,0]",
    ),
    Rule(
        "dagger.episodes_per_category",
        "int",
        ge=1,
        nullable=True,
        what="episodes per train scene per category and round; null: the dataset's",
        example=2,
    ),
    Rule(
        "dagger.num_scenes",
        "int",
        ge=1,
        nullable=True,
        what="train scenes used; null: all",
        example=16,
    ),
    Rule("dagger.num_shards", "int", ge=1, what="shards per round", example=2),
    Rule("dagger.workers", "int", ge=1, what="parallel shard rollouts", example=2),
    Rule(
        "dagger.launcher",
        "str",
        choices=("joblib", "submitit"),
        what="where a round's shards run",
        example="joblib",
    ),
    Rule(
        "dagger.submitit.cluster",
        "str",
        choices=("slurm", "local"),
        nullable=True,
        what="null: slurm where available, else local",
        example="slurm",
        when=lambda c: c.dagger.get("launcher") == "submitit",
    ),
    Rule(
        "dagger.submitit.timeout_min",
        "int",
        ge=1,
        what="minutes a shard job may run",
        example=120,
        when=lambda c: c.dagger.get("launcher") == "submitit",
    ),
    Rule("dagger.batch_size", "int", ge=1, what="environments stepping together", example=16),
    Rule("dagger.train_mode", "str", choices=("finetune", "scratch"), example="finetune"),
    Rule("dagger.epochs_per_round", "int", ge=1, what="fine-tuning epochs per round", example=4),
    Rule(
        "dagger.test_rounds",
        "str",
        choices=("none", "last", "all"),
        what="rounds whose policies are also rolled out on the test episodes",
        example="all",
    ),
    Rule(
        "dagger.test_ks",
        "list",
        nullable=True,
        check=_top_ks_problem,
        what="top-k values of the test rollouts; null: eval.sampling.k",
        example="[1,2]",
    ),
    Rule(
        "dagger.eval_num_per_category",
        "int",
        ge=1,
        nullable=True,
        what="val episodes per category; null: all",
        example=4,
    ),
    *(
        r
        for r in EVALUATE
        if r.key
        in ("eval.online.seed", "eval.online.context_length", "eval.online.batch_size", "eval.stop")
    ),
)


def _scene_range(section: str) -> tuple[Rule, ...]:
    """`<section>.train_scenes` and `<section>.eval`: the scenes a GridHouse trainer draws from."""
    return (
        Rule(f"{section}.train_scenes.seed_start", "int", ge=0, what="first train scene seed",
             example=0),
        Rule(f"{section}.train_scenes.count", "int", ge=1, what="train scenes to draw from",
             example=100000),
        Rule(f"{section}.eval.scenes", "int", ge=1, what="held-out val-split scenes", example=8),
        Rule(f"{section}.eval.seed", "int", what="held-out views seed", example=12345),
    )  # fmt: skip


def _trainer(section: str, steps: int) -> tuple[Rule, ...]:
    """The optimisation settings pretrain and stop_detector share, under `section`."""
    return (
        Rule(f"{section}.seed", "int", what="run seed", example=0),
        Rule(f"{section}.steps", "int", ge=1, what="optimiser steps", example=steps),
        Rule(f"{section}.batch_size", "int", ge=1, what="view pairs per step", example=64),
        Rule(f"{section}.lr", "float", gt=0, what="the head's learning rate", example=1e-3),
        Rule(f"{section}.encoder_lr", "float", gt=0, what="the encoder's learning rate",
             example=5e-4),
        Rule(f"{section}.weight_decay", "float", ge=0, what="AdamW weight decay", example=0.05),
        Rule(f"{section}.warmup", "int", ge=0, what="linear warm-up steps", example=100),
        Rule(f"{section}.log_every", "int", ge=1, what="steps between logged losses", example=25),
        Rule(f"{section}.ckpt_every", "int", ge=1, what="steps between checkpoints", example=100),
        Rule(f"{section}.progress", "bool", what="show a progress bar", example=True),
        *_scene_range(section),
        Rule("torch_threads", "int", ge=1, nullable=True, what="torch CPU threads; null: "
             "torch's default", example=1),
    )  # fmt: skip


PRETRAIN = (
    *_trainer("pretrain", 3000),
    Rule("pretrain.retrieval", "int", ge=0, what="(twin, goal) pairs per step for the InfoNCE "
         "term; 0: none", example=16),
    Rule("pretrain.visible_share", "float", ge=0, le=1, what="share of a batch drawn from "
         "goal-in-view pairs", example=0.0),
    Rule("pretrain.render_size", "int", ge=1, what="views are rendered at this size",
         example=64),
    Rule("pretrain.image_size", "int", ge=1, what="the encoder's input size", example=56),
    Rule("pretrain.places", "int", ge=1, what="goal views per scene bank", example=16),
    Rule("pretrain.slots", "int", ge=1, what="scene banks held at once", example=4),
    Rule("pretrain.refresh_every", "int", ge=1, what="steps a bank lives", example=400),
    Rule("pretrain.head_hidden", "int", ge=1, what="the head's hidden width", example=256),
    Rule("pretrain.freeze_encoder", "bool", what="train the head only", example=False),
    Rule("pretrain.objective", "str", choices=("pair", "localizer"), what="pair: this encoder "
         "pretraining; localizer: ColumnNet for localizer=learned", example="pair"),
)  # fmt: skip

# `python -m ignav.pretrain +experiment=localizer` (pretrain.objective=localizer).
PRETRAIN_LOCALIZER = (
    *(r for r in _trainer("pretrain", 7000) if r.key not in ("pretrain.batch_size",
                                                            "pretrain.encoder_lr")),
    Rule("pretrain.objective", "str", choices=("localizer",), example="localizer"),
    Rule("pretrain.scenes_per_step", "int", ge=1, what="scenes a batch draws from", example=2),
    Rule("pretrain.pairs_per_scene", "int", ge=1, what="(goal, view) pairs per scene and step",
         example=12),
    Rule("pretrain.lr_halve_every", "int", ge=1, what="steps between halvings of the learning "
         "rate", example=2000),
    Rule("pretrain.temperature", "float", gt=0, what="of the InfoNCE over columns", example=0.1),
    Rule("pretrain.match_weight", "float", ge=0, what="InfoNCE weight (depth: 1)", example=1.0),
    Rule("pretrain.net.rows", "int", ge=2, what="rows the image is resized to", example=64),
    Rule("pretrain.net.channels", "list", what="row-halving conv widths", example="[16,32,32]"),
    Rule("pretrain.net.hidden", "int", ge=1, what="1-D conv width", example=64),
    Rule("pretrain.net.column_layers", "int", ge=0, what="1-D convs along the columns",
         example=2),
    Rule("pretrain.net.kernel", "int", ge=1, what="their kernel (odd)", example=5),
    Rule("pretrain.net.desc_dim", "int", ge=1, what="descriptor size", example=16),
    Rule("pretrain.pairs.towards", "float", ge=0, le=1, what="share of views turned towards the "
         "goal", example=0.8),
    Rule("pretrain.pairs.near_wall", "float", ge=0, le=1, what="share of goals facing a near "
         "wall", example=0.25),
    Rule("pretrain.pairs.near_wall_m", "float", gt=0, what="metres", example=0.75),
    Rule("pretrain.pairs.match_m", "float", gt=0, what="hit points this close correspond (m)",
         example=0.05),
    Rule("pretrain.eval.column_pairs", "int", ge=1, what="held-out column pairs per scene",
         example=24),
    Rule("pretrain.eval.goals_per_scene", "int", ge=1, what="held-out localiser goals per scene",
         example=12),
)  # fmt: skip

STOP_DETECTOR = (
    *_trainer("detector", 3000),
    Rule("detector.hidden", "int", ge=1, what="the head's hidden width", example=256),
    Rule("detector.region.radius", "float", gt=0, what="geodesic radius (m) of the STOP region",
         example=0.75),
    Rule("detector.region.angle_deg", "float", ge=0, le=180, what="largest heading difference "
         "to the goal's inside the STOP region", example=30.0),
    *(
        Rule(f"detector.pairs.{k}", "int", ge=0, what=what, example=ex)
        for k, what, ex in (
            ("near", "views per goal within near_radius", 16),
            ("behind", "views per goal on the way in, behind_range m back", 12),
            ("room", "views per goal anywhere in its room", 8),
            ("far", "views per goal anywhere in the scene", 4),
            ("lookalike", "views per goal at its look-alike places (hard negatives)", 0),
        )
    ),
    Rule("detector.pairs.goals_per_scene", "int", ge=1, what="goal poses per scene", example=8),
    Rule("detector.pairs.near_radius", "float", gt=0, what="metres", example=2.0),
    Rule("detector.pairs.scenes_per_chunk", "int", ge=1, what="scenes rendered at a time",
         example=16),
    Rule("encoder.trainable", "bool", what="the detector trains its CNN with the head",
         example=True),
)  # fmt: skip

SCHEMAS: dict[str, tuple[Rule, ...]] = {
    "collect": COLLECT,
    "features": FEATURES,
    "train": TRAIN,
    "evaluate": EVALUATE,
    "dagger": DAGGER,
    "pretrain": PRETRAIN,
    "pretrain_localizer": PRETRAIN_LOCALIZER,
    "stop_detector": STOP_DETECTOR,
}


def validate_app(cfg, app: str) -> None:
    """`validate(cfg, SCHEMAS[app])`, after refusing a key that a structured group lacks (one
    added with `++eval.x=...`): the one call at the top of each app's main."""
    for name, cls in GROUPS.items():
        if cfg.get(name) is not None:
            check_known(cls, name, cfg[name])
    validate(cfg, SCHEMAS[app])


__all__ = ["SCHEMAS", "Rule", "missing_keys", "problem", "validate", "validate_app"]
