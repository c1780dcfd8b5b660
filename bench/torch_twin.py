"""A PyTorch twin of jaxstyle's stylizer and motion generator: same layers, shapes and losses, our weights.

Used by bench/bench_twin.py (speed of the same computation in both frameworks)
and tests/test_torch_twin.py (the twin's outputs and loss terms equal ours).
It needs the optional extra ``pip install -e .[bench]`` (the CPU build of torch);
nothing in the jaxstyle package imports torch.

The twin mirrors jaxstyle.nn / jaxstyle.models module for module, with the
same attribute names, so that ``load_flax_params`` can copy a Flax parameter
state over by path (Linear kernels transposed, LayerNorm scale -> weight,
Embed embedding -> weight). Features are [B, T, J, D]; attention runs as
batched [N, H, S, c] tensors through ``scaled_dot_product_attention``.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

TIME, JOINTS = 1, 2  # axes of [B, T, J, D] features
LAYER_NORM_EPS = 1e-6  # flax.nnx.LayerNorm's default epsilon


def gelu(x: torch.Tensor) -> torch.Tensor:
    return F.gelu(x, approximate="tanh")  # jax.nn.gelu's default is the tanh approximation


def frame_weights(mask: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    return mask.to(like.dtype)[:, :, None, None]


def moments(x: torch.Tensor, dim: int, mask: torch.Tensor | None = None):
    """Mean and (biased) variance over `dim`, over the valid frames of `mask` [B, T] when dim is time."""
    if mask is None or dim != TIME:
        var, mean = torch.var_mean(x, dim=dim, keepdim=True, correction=0)
        return mean, var
    w = frame_weights(mask, x)
    count = w.sum(dim, keepdim=True).clamp_min(1.0)
    mean = (x * w).sum(dim, keepdim=True) / count
    var = ((x - mean).square() * w).sum(dim, keepdim=True) / count
    return mean, var


def instance_norm(x: torch.Tensor, dim: int, mask: torch.Tensor | None = None, eps: float = 1e-5):
    mean, var = moments(x, dim, mask)
    return (x - mean) * torch.rsqrt(var + eps)


class Attention(nn.Module):
    """Self-attention over S of x [N, S, D] with `heads` heads; key_mask [N, S] (True: may be attended)."""

    def __init__(self, dim: int, heads: int):
        super().__init__()
        self.heads = heads
        self.qkv = nn.Linear(dim, 3 * dim)
        self.out = nn.Linear(dim, dim)

    def forward(self, x: torch.Tensor, key_mask: torch.Tensor | None = None) -> torch.Tensor:
        n, s, d = x.shape
        q, k, v = self.qkv(x).view(n, s, 3, self.heads, d // self.heads).permute(2, 0, 3, 1, 4).unbind(0)
        attn_mask = None if key_mask is None else key_mask[:, None, None, :]
        y = F.scaled_dot_product_attention(q, k, v, attn_mask=attn_mask)  # [N, H, S, c]
        return self.out(y.transpose(1, 2).reshape(n, s, d))


def spatial_attention(attn: Attention, x: torch.Tensor) -> torch.Tensor:
    """Across the joints of each frame: [B, T, J, D] -> same."""
    b, t, j, d = x.shape
    return attn(x.reshape(b * t, j, d)).view(b, t, j, d)


def temporal_attention(attn: Attention, x: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
    """Across the valid frames of each joint: [B, T, J, D], mask [B, T] -> same."""
    b, t, j, d = x.shape
    xt = x.transpose(1, 2).reshape(b * j, t, d)
    key_mask = None if mask is None else mask[:, None, :].expand(b, j, t).reshape(b * j, t)
    return attn(xt, key_mask).view(b, j, t, d).transpose(1, 2)


class MLP(nn.Module):
    def __init__(self, dim: int, ratio: int):
        super().__init__()
        self.fc1 = nn.Linear(dim, ratio * dim)
        self.fc2 = nn.Linear(ratio * dim, dim)

    def forward(self, x):
        return self.fc2(gelu(self.fc1(x)))


class JointEmbedding(nn.Module):
    def __init__(self, joints: int, dim: int):
        super().__init__()
        self.linear = nn.Linear(3, dim)
        self.spatial = nn.Parameter(torch.zeros(joints, dim))

    def forward(self, x):
        return self.linear(x) + self.spatial


class TemporalEmbedding(nn.Module):
    def __init__(self, frames: int, dim: int):
        super().__init__()
        self.table = nn.Parameter(torch.zeros(frames, dim))

    def forward(self, x):
        return x + self.table[: x.shape[1]][None, :, None, :]


class ChannelAffine(nn.Module):
    def __init__(self, dim: int):
        super().__init__()
        self.scale = nn.Parameter(torch.ones(dim))
        self.shift = nn.Parameter(torch.zeros(dim))

    def forward(self, x):
        return x * self.scale + self.shift


def layer_norm(dim: int, enabled: bool) -> nn.Module | None:
    return nn.LayerNorm(dim, eps=LAYER_NORM_EPS) if enabled else None


def maybe(norm: nn.Module | None, x: torch.Tensor) -> torch.Tensor:
    return norm(x) if norm is not None else x


class SA(nn.Module):
    def __init__(self, dim, heads, mlp_ratio, layer_norm_on=True):
        super().__init__()
        self.attn, self.mlp = Attention(dim, heads), MLP(dim, mlp_ratio)
        self.norm1, self.norm2 = layer_norm(dim, layer_norm_on), layer_norm(dim, layer_norm_on)

    def forward(self, x, mask=None):
        x = x + spatial_attention(self.attn, maybe(self.norm1, x))
        return x + self.mlp(maybe(self.norm2, x))


class TA(nn.Module):
    def __init__(self, dim, heads, mlp_ratio, frames, layer_norm_on=True):
        super().__init__()
        self.pos = TemporalEmbedding(frames, dim)
        self.attn, self.mlp = Attention(dim, heads), MLP(dim, mlp_ratio)
        self.norm1, self.norm2 = layer_norm(dim, layer_norm_on), layer_norm(dim, layer_norm_on)

    def forward(self, x, mask=None):
        x = self.pos(x)
        x = x + temporal_attention(self.attn, maybe(self.norm1, x), mask)
        return x + self.mlp(maybe(self.norm2, x))


class SAIN(nn.Module):
    def __init__(self, dim, heads, mlp_ratio, residual=False):
        super().__init__()
        self.residual = residual
        self.in1, self.in2 = ChannelAffine(dim), ChannelAffine(dim)
        self.attn, self.mlp = Attention(dim, heads), MLP(dim, mlp_ratio)

    def forward(self, x, mask=None):
        h = self.in1(instance_norm(x, JOINTS))
        x = (x if self.residual else h) + spatial_attention(self.attn, h)
        h = self.in2(instance_norm(x, JOINTS))
        return (x if self.residual else h) + self.mlp(h)


class TAIN(nn.Module):
    def __init__(self, dim, heads, mlp_ratio, frames, residual=False):
        super().__init__()
        self.pos = TemporalEmbedding(frames, dim)
        self.residual = residual
        self.in1, self.in2 = ChannelAffine(dim), ChannelAffine(dim)
        self.attn, self.mlp = Attention(dim, heads), MLP(dim, mlp_ratio)

    def forward(self, x, mask=None):
        x = self.pos(x)
        h = self.in1(instance_norm(x, TIME, mask))
        x = (x if self.residual else h) + temporal_attention(self.attn, h, mask)
        h = self.in2(instance_norm(x, TIME, mask))
        return (x if self.residual else h) + self.mlp(h)


class DynamicAdaIN(nn.Module):
    def __init__(self, dim, dim_axis, residual=False):
        super().__init__()
        self.axis, self.residual = dim_axis, residual
        self.to_gamma_beta = nn.Linear(dim, 2 * dim)
        self.gate_content = nn.Linear(dim, dim)
        self.gate_style = nn.Linear(dim, dim, bias=False)

    def forward(self, x, style, mask=None):
        gamma, beta = self.to_gamma_beta(style)[:, None].chunk(2, dim=-1)  # [B, 1, J, D] each
        mean, var = moments(x, self.axis, mask)
        normed = (x - mean) * torch.rsqrt(var + 1e-5)
        gate = torch.sigmoid(self.gate_content(normed) + self.gate_style(style)[:, None])
        if self.residual:
            return x + gate * (torch.tanh(gamma) * (x - mean) + beta)
        return normed * (1.0 + gate * gamma) + gate * beta


class SADA(nn.Module):
    def __init__(self, dim, heads, mlp_ratio, residual=False):
        super().__init__()
        self.adain = DynamicAdaIN(dim, JOINTS, residual)
        self.attn, self.mlp = Attention(dim, heads), MLP(dim, mlp_ratio)
        self.norms = PreNorms(dim, residual)

    def forward(self, x, style, mask=None):
        h = self.adain(x, style, mask)
        h = h + spatial_attention(self.attn, maybe(self.norms.norm1, h))
        return h + self.mlp(maybe(self.norms.norm2, h))


class TADA(nn.Module):
    def __init__(self, dim, heads, mlp_ratio, frames, residual=False):
        super().__init__()
        self.pos = TemporalEmbedding(frames, dim)
        self.adain = DynamicAdaIN(dim, TIME, residual)
        self.attn, self.mlp = Attention(dim, heads), MLP(dim, mlp_ratio)
        self.norms = PreNorms(dim, residual)

    def forward(self, x, style, mask=None):
        h = self.adain(self.pos(x), style, mask)
        h = h + temporal_attention(self.attn, maybe(self.norms.norm1, h), mask)
        return h + self.mlp(maybe(self.norms.norm2, h))


class PreNorms(nn.Module):
    def __init__(self, dim, enabled):
        super().__init__()
        self.norm1, self.norm2 = layer_norm(dim, enabled), layer_norm(dim, enabled)


def sa_ta_blocks(cfg, spatial=None, temporal=None) -> nn.ModuleList:
    """cfg.depth rounds of a spatial then a temporal block (SA, TA unless other makers are given)."""
    spatial = spatial or (lambda: SA(cfg.dim, cfg.heads, cfg.mlp_ratio, cfg.layer_norm))
    temporal = temporal or (lambda: TA(cfg.dim, cfg.heads, cfg.mlp_ratio, cfg.frames, cfg.layer_norm))
    blocks = []
    for _ in range(cfg.depth):
        if cfg.spatial:
            blocks.append(spatial())
        if cfg.temporal:
            blocks.append(temporal())
    return nn.ModuleList(blocks)


def run_blocks(blocks, h, *args):
    for block in blocks:
        h = block(h, *args)
    return h


def pool_time(x, mask):
    w = frame_weights(mask, x)
    return (x * w).sum(1) / w.sum(1).clamp_min(1.0)


def pool(x, mask):
    return pool_time(x, mask).mean(1)


class StyleExtractor(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.embed = JointEmbedding(cfg.joints, cfg.dim)
        self.blocks = sa_ta_blocks(cfg)

    def forward(self, x, mask):
        return run_blocks(self.blocks, self.embed(x), mask)


class ContentExtractor(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.embed = JointEmbedding(cfg.joints, cfg.dim)
        self.blocks = sa_ta_blocks(
            cfg, lambda: SAIN(cfg.dim, cfg.heads, cfg.mlp_ratio, cfg.content_residual),
            lambda: TAIN(cfg.dim, cfg.heads, cfg.mlp_ratio, cfg.frames, cfg.content_residual))

    def forward(self, x, mask):
        return run_blocks(self.blocks, self.embed(x), mask)


class StyleInjector(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        residual = cfg.injection == "residual"
        blocks = []
        for _ in range(cfg.depth):
            if cfg.temporal:
                blocks.append(TADA(cfg.dim, cfg.heads, cfg.mlp_ratio, cfg.frames, residual))
            if cfg.spatial:
                blocks.append(SADA(cfg.dim, cfg.heads, cfg.mlp_ratio, residual))
        self.blocks = nn.ModuleList(blocks)
        self.out = nn.Linear(cfg.dim, 3)
        self.output_residual = cfg.output_residual

    def forward(self, content, style, mask):
        h, base = (content[..., :-3], content[..., -3:]) if self.output_residual else (content, None)
        h = self.out(run_blocks(self.blocks, h, style, mask))
        return h if base is None else base + h


class ProjectionHead(nn.Module):
    def __init__(self, dim):
        super().__init__()
        self.fc1, self.fc2 = nn.Linear(dim, dim), nn.Linear(dim, dim)

    def forward(self, x):
        return self.fc2(gelu(self.fc1(x)))


class LabelCode(nn.Module):
    """The label-conditioned style code: a learned code per style (jaxstyle.models.style_code.LabelCode)."""

    def __init__(self, cfg):
        super().__init__()
        self.table = nn.Parameter(torch.zeros(cfg.num_styles, cfg.joints, cfg.dim))


class Stylizer(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.style_extractor = StyleExtractor(cfg)
        self.content_extractor = ContentExtractor(cfg)
        self.style_injector = StyleInjector(cfg)
        self.output_residual = cfg.output_residual
        self.style_head = ProjectionHead(cfg.dim) if cfg.projection_head else None
        self.content_head = ProjectionHead(cfg.dim) if cfg.projection_head else None
        self.style_code = LabelCode(cfg) if cfg.style_source == "label" else None

    def content_features(self, x, mask):
        cf = self.content_extractor(x, mask)
        return torch.cat([cf, x], dim=-1) if self.output_residual else cf

    def content_channels(self, cf):
        return cf[..., :-3] if self.output_residual else cf

    def style_embedding(self, sf, mask):
        return maybe(self.style_head, pool(sf, mask))

    def content_embedding(self, cf, mask):
        return maybe(self.content_head, pool(self.content_channels(cf), mask))


class MotionGenerator(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.latent_dim = cfg.latent_dim
        self.encoder = StyleExtractor(cfg)
        self.action_token = nn.Embedding(cfg.num_actions, cfg.dim)
        self.to_posterior = nn.Linear(2 * cfg.dim, 2 * cfg.latent_dim)
        self.to_code = nn.Linear(cfg.latent_dim + cfg.dim, cfg.dim)
        self.queries = nn.Parameter(torch.zeros(cfg.frames, cfg.joints, cfg.dim))
        self.joint_code = nn.Parameter(torch.zeros(cfg.joints, cfg.dim))
        self.to_weights = nn.Linear(cfg.dim, cfg.decoder_bases)
        self.bases = nn.Parameter(torch.zeros(cfg.decoder_bases, cfg.frames, cfg.joints, cfg.dim))
        self.decoder = sa_ta_blocks(cfg)
        self.out = nn.Linear(cfg.dim, 3)

    def forward(self, x, mask, action, noise):
        """Reconstruction [B, T, J, 3], posterior mean and log-variance; `noise` [B, Z] ~ N(0, I)."""
        token = self.action_token(action)
        mean, log_var = self.to_posterior(torch.cat([pool(self.encoder(x, mask), mask), token], -1)).chunk(2, -1)
        log_var = log_var.clamp(-12.0, 8.0)
        code = self.to_code(torch.cat([mean + torch.exp(0.5 * log_var) * noise, token], -1))
        t = x.shape[1]
        mix = (self.to_weights(code) @ self.bases[:, :t].flatten(1)).view(x.shape[0], t, *self.bases.shape[2:])
        h = self.queries[:t][None] + self.joint_code[None, None] + code[:, None, None, :] + mix
        return self.out(run_blocks(self.decoder, h, mask)), mean, log_var


MODELS = {"stylizer": Stylizer, "generator": MotionGenerator}


def load_flax_params(module: nn.Module, flax_state) -> nn.Module:
    """Copies a Flax nnx parameter state (nnx.State or its pure dict) into `module` by path; returns it.

    Raises ValueError naming the path when a parameter is missing, left over or of another shape.
    """
    from flax import nnx
    import jax

    pure = flax_state if isinstance(flax_state, dict) else nnx.to_pure_dict(flax_state)
    flat = {".".join(str(getattr(k, "key", getattr(k, "idx", k))) for k in path): np.asarray(leaf)
            for path, leaf in jax.tree_util.tree_leaves_with_path(pure)}
    used = set()
    with torch.no_grad():
        for name, param in module.named_parameters():
            source, transpose = flax_path(module, name)
            if source not in flat:
                raise ValueError(f"the twin's parameter {name} has no Flax parameter {source}")
            value = flat[source].T if transpose else flat[source]
            if tuple(value.shape) != tuple(param.shape):
                raise ValueError(f"parameter {source}: Flax shape {value.shape}, twin shape {tuple(param.shape)}")
            param.copy_(torch.from_numpy(np.array(value, np.float32)))
            used.add(source)
    left = sorted(set(flat) - used)
    if left:
        raise ValueError(f"Flax parameters without a twin: {', '.join(left)}")
    return module


def flax_path(module: nn.Module, name: str) -> tuple[str, bool]:
    """(Flax path, transposed?) of the twin's parameter `name` (e.g. "out.weight" -> ("out.kernel", True))."""
    prefix, _, pname = name.rpartition(".")
    sub = module.get_submodule(prefix)
    if isinstance(sub, nn.Linear):
        leaf, transpose = {"weight": "kernel", "bias": "bias"}[pname], pname == "weight"
    elif isinstance(sub, nn.LayerNorm):
        leaf, transpose = {"weight": "scale", "bias": "bias"}[pname], False
    elif isinstance(sub, nn.Embedding):
        leaf, transpose = "embedding", False
    else:
        leaf, transpose = pname, False
    return (f"{prefix}.{leaf}" if prefix else leaf), transpose


def twin_of(branch: str, model_cfg, flax_params) -> nn.Module:
    """The twin network of `branch` ("stylizer" or "generator") with the given Flax parameters."""
    return load_flax_params(MODELS[branch](model_cfg), flax_params)


# ---- losses (jaxstyle/losses.py) ----

def supervised_contrastive(features, labels, temperature):
    z = features * torch.rsqrt((features * features).sum(-1, keepdim=True).clamp_min(1e-16))
    b = z.shape[0]
    not_self = ~torch.eye(b, dtype=torch.bool, device=z.device)
    logits = ((z @ z.T) / temperature).masked_fill(~not_self, -1e9)
    log_prob = logits - torch.logsumexp(logits, dim=1, keepdim=True)
    positive = not_self & (labels[:, None] == labels[None, :])
    n_pos = positive.sum(1)
    per_anchor = -torch.where(positive, log_prob, 0.0).sum(1) / n_pos.clamp_min(1)
    has_pos = n_pos > 0
    return torch.where(has_pos, per_anchor, 0.0).sum() / has_pos.sum().clamp_min(1)


def masked_mse(prediction, target, mask):
    w = mask.to(prediction.dtype).reshape(mask.shape + (1,) * (prediction.ndim - 2))
    count = (w.sum() * (prediction.numel() // mask.numel())).clamp_min(1.0)
    return ((prediction - target).square() * w).sum() / count


def reconstruction(prediction, target, mask, velocity_weight=0.0, scale=None):
    if scale is not None:
        prediction, target = prediction * scale, target * scale
    loss = masked_mse(prediction, target, mask)
    if velocity_weight:
        vmask = mask[:, 1:] & mask[:, :-1]
        loss = loss + velocity_weight * masked_mse(prediction.diff(dim=1), target.diff(dim=1), vmask)
    return loss


def kl_divergence(mean, log_var):
    return (0.5 * (mean.square() + log_var.exp() - 1.0 - log_var).sum(-1)).mean()


def square_partner(batch_size: int, within) -> torch.Tensor:
    slot = torch.arange(batch_size)
    return (slot // 4) * 4 + torch.tensor(within)[slot % 4]


PARTNER, SAME_STYLE, CROSS = (2, 3, 0, 1), (1, 0, 3, 2), (3, 2, 1, 0)  # as in jaxstyle.training.steps


def stylizer_loss(model: Stylizer, batch: dict, cfg) -> tuple[torch.Tensor, dict]:
    """Total loss and its terms, as jaxstyle.training.steps.stylizer_loss."""
    x, m = batch["motion"], batch["mask"]
    b, scale = x.shape[0], _scale(cfg, x)
    inj = model.style_injector
    sf = model.style_extractor(x, m)
    cf = model.content_features(x, m)
    code = model.style_code.table[batch["style"]] if model.style_code is not None else pool_time(sf, m)
    terms = {"recon": reconstruction(inj(cf, code, m), x, m, cfg.velocity, scale)}
    total = cfg.recon * terms["recon"]
    if cfg.style_con:
        terms["style_con"] = supervised_contrastive(model.style_embedding(sf, m), batch["style"], cfg.temperature)
        total = total + cfg.style_con * terms["style_con"]
    if cfg.content_con:
        terms["content_con"] = supervised_contrastive(model.content_embedding(cf, m), batch["action"],
                                                      cfg.temperature)
        total = total + cfg.content_con * terms["content_con"]
    if cfg.style_swap:
        terms["style_swap"] = reconstruction(inj(cf, code[square_partner(b, SAME_STYLE)], m), x, m, cfg.velocity,
                                             scale)
        total = total + cfg.style_swap * terms["style_swap"]
    if cfg.pair or cfg.style_cycle:
        ref_code = code[square_partner(b, CROSS)]
        restyled = inj(cf, ref_code, m)
        if cfg.pair:
            valid = m & batch["target_valid"][:, None]
            terms["pair"] = reconstruction(restyled, batch["target"], valid, cfg.velocity, scale)
            total = total + cfg.pair * terms["pair"]
        if cfg.style_cycle:
            cycled = pool_time(model.style_extractor(restyled, m), m)
            terms["style_cycle"] = (cycled - ref_code.detach()).square().mean()
            total = total + cfg.style_cycle * terms["style_cycle"]
    if cfg.content_pre:
        transferred = inj(cf, code[square_partner(b, PARTNER)], m)
        out = model.content_channels(model.content_features(transferred, m))
        terms["content_pre"] = masked_mse(out, model.content_channels(cf), m)
        total = total + cfg.content_pre * terms["content_pre"]
    return total, terms


def _scale(cfg, x):
    scale = cfg.position_scale(x.shape[2])
    return None if scale is None else torch.from_numpy(scale).to(x.dtype)


def generator_loss(model: MotionGenerator, batch: dict, cfg) -> tuple[torch.Tensor, dict]:
    """Total loss and its terms, as jaxstyle.training.steps.generator_loss; batch["noise"] [B, Z] or drawn here."""
    x, m = batch["motion"], batch["mask"]
    noise = batch.get("noise")
    if noise is None:
        noise = torch.randn(x.shape[0], model.latent_dim)
    recon, mean, log_var = model(x, m, batch["action"], noise)
    terms = {"recon": reconstruction(recon, x, m, cfg.velocity), "kl": kl_divergence(mean, log_var)}
    return cfg.gen_recon * terms["recon"] + cfg.kl * terms["kl"], terms


LOSSES = {"stylizer": stylizer_loss, "generator": generator_loss}


def to_torch(batch: dict) -> dict:
    """A numpy batch of jaxstyle (motion, mask, labels, ...) as torch tensors (labels int64)."""
    out = {}
    for name, value in batch.items():
        value = np.asarray(value)
        out[name] = torch.from_numpy(value.astype(np.int64) if value.dtype.kind in "iu" else value.copy())
    return out


def make_train_step(branch: str, model: nn.Module, cfg, learning_rate: float, grad_clip: float,
                    compile_loss: bool = False):
    """(step, optimizer): step(batch) runs forward, backward, global-norm clipping and Adam; returns the terms.

    Adam at `learning_rate` after clipping at `grad_clip` (none when <= 0), as
    jaxstyle.training.steps.make_optimizer. `compile_loss` wraps the forward
    and loss in torch.compile.
    """
    loss_fn = LOSSES[branch]
    forward = (lambda batch: loss_fn(model, batch, cfg))
    if compile_loss:
        forward = torch.compile(forward)
    optimizer = torch.optim.Adam(model.parameters(), lr=learning_rate, foreach=True)
    params = list(model.parameters())

    def step(batch):
        optimizer.zero_grad(set_to_none=True)
        total, terms = forward(batch)
        total.backward()
        norm = torch.nn.utils.clip_grad_norm_(params, grad_clip if grad_clip > 0 else float("inf"))
        optimizer.step()
        return {**{k: v.detach() for k, v in terms.items()}, "loss": total.detach(), "grad_norm": norm}

    return step, optimizer
