"""Pointer network of the Sequence Optimization layer (paper §4.3, eq. 14–16).

Architecture (Vinyals et al. 2015; Bello et al. 2016, with the paper's change to the decoder start):

- ``f^e``: one embedding for the robot start ``p_0`` and the task coordinates ``p_k`` (the paper
  uses one function for both). Default ``"mlp"`` is the eq.-5 style
  ``f(x) = W2 · LN(GELU(W1 · x + b1)) + b2``; ``"linear"`` is Bello's linear embedding.
- Encoder: ``nn.LSTM`` over the task embeddings ``e_1..e_n`` (eq. 14) → ``h_k`` and
  ``(h_last, c_last)``. Padding at the end of a row is skipped with a packed sequence, so
  ``h_last`` is the state after the row's last real task.
- Decoder: ``nn.LSTMCell`` started from ``(h_last, c_last)``; its first input is ``e_0``, the
  robot-position embedding, not a learned ``<start>`` token (eq. 15). Later inputs are the
  embedding of the task chosen at the previous step.
- Pointer: additive attention ``u_k = vᵀ tanh(W1 · h_k + W2 · q_t)`` (eq. 16). As in Bello et al.,
  ``q_t`` is the decoder output ``d_t`` refined by ``n_glimpses`` glimpses (default 1) and the
  logits are clipped as ``C · tanh(u)`` with ``C = tanh_clip`` (default 10); set
  ``n_glimpses = 0`` and ``tanh_clip = 0`` for the bare eq. 16.
- Masking: visited tasks and padding get logit ``-inf``. A row whose real tasks are all placed
  keeps decoding a dummy choice with log-probability 0 and action ``-1``.

All coordinates the network sees are normalised by the map size (``[0, 1]`` on the paper's
20 × 20 map); :class:`SequencePolicy` does the normalisation. Its single-instance greedy order
runs the recurrent loops in numpy with the same weights (a test checks it matches the batched
torch decoder), because torch's per-op overhead dominates at batch 1.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from torch.nn.utils.rnn import pack_padded_sequence, pad_packed_sequence

from mrta_opt.errors import InputError

CHECKPOINT_FORMAT = "mrta-sequence-policy/1"


@dataclass(frozen=True)
class PointerConfig:
    """Network shape. Defaults: Table 1 (h = 128, GELU) and Bello et al. (1 glimpse, C = 10)."""

    hidden: int = 128
    """Embedding and LSTM width (Table 1: "dimensions of all linear hidden layer" = 128)."""
    embedding: str = "mlp"
    """``"mlp"`` (eq.-5 style, GELU + LayerNorm) or ``"linear"``."""
    n_glimpses: int = 1
    """Glimpses before the pointer (Bello et al.); 0 = plain eq. 16."""
    tanh_clip: float = 10.0
    """Logit clipping C · tanh(u) (Bello et al.); 0 disables it."""
    critic_process: int = 3
    """Process-block glimpses of the critic (Bello et al. use 3)."""

    def __post_init__(self) -> None:
        if self.hidden < 1:
            raise InputError("hidden", f"must be >= 1, got {self.hidden}")
        if self.embedding not in ("mlp", "linear"):
            raise InputError("embedding", f"expected 'mlp' or 'linear', got {self.embedding!r}")
        if self.n_glimpses < 0 or self.critic_process < 0:
            raise InputError("n_glimpses", "glimpse counts must be >= 0")
        if self.tanh_clip < 0:
            raise InputError("tanh_clip", f"must be >= 0, got {self.tanh_clip}")


def make_embedding(config: PointerConfig) -> nn.Module:
    """``f^e``: ``[..., 2] -> [..., hidden]``."""
    h = config.hidden
    if config.embedding == "linear":
        return nn.Linear(2, h)
    return nn.Sequential(nn.Linear(2, h), nn.GELU(), nn.LayerNorm(h), nn.Linear(h, h))


class Attention(nn.Module):
    """Additive attention ``u_k = vᵀ tanh(W_ref · h_k + W_q · q)`` (eq. 16).

    ``project(ref: [B, N, H]) -> [B, N, H]`` is computed once per instance;
    ``forward(query: [B, H], ref_proj: [B, N, H]) -> u: [B, N]``.
    """

    def __init__(self, hidden: int):
        super().__init__()
        self.w_ref = nn.Linear(hidden, hidden, bias=False)
        self.w_q = nn.Linear(hidden, hidden)
        bound = 1.0 / math.sqrt(hidden)
        self.v = nn.Parameter(torch.empty(hidden).uniform_(-bound, bound))

    def project(self, ref: torch.Tensor) -> torch.Tensor:
        return self.w_ref(ref)

    def forward(self, query: torch.Tensor, ref_proj: torch.Tensor) -> torch.Tensor:
        return torch.tanh(ref_proj + self.w_q(query).unsqueeze(1)) @ self.v


def glimpse(att: Attention, query: torch.Tensor, ref_proj: torch.Tensor, avail: torch.Tensor) -> torch.Tensor:
    """Bello's glimpse: attention-weighted sum of ``ref_proj`` over available entries. ``[B, H]``."""
    u = att(query, ref_proj).masked_fill(~avail, float("-inf"))
    return torch.einsum("bn,bnh->bh", torch.softmax(u, dim=-1), ref_proj)


def encode(embed: nn.Module, lstm: nn.LSTM, x: torch.Tensor, lengths: torch.Tensor | None):
    """Run ``lstm`` over ``embed(x)``; x: ``[B, N, 2]``, lengths: ``[B]`` (real rows first).

    Returns ``e: [B, N, H]``, ``h_k: [B, N, H]`` (zeros at padding), ``(h_last, c_last): [B, H]``.
    """
    e = embed(x)
    if lengths is None or bool((lengths == x.shape[1]).all()):
        out, (h, c) = lstm(e)
    else:
        packed = pack_padded_sequence(e, lengths.cpu(), batch_first=True, enforce_sorted=False)
        out, (h, c) = lstm(packed)
        out, _ = pad_packed_sequence(out, batch_first=True, total_length=x.shape[1])
    return e, out, (h[0], c[0])


def valid_mask(lengths: torch.Tensor | None, batch: int, n: int) -> torch.Tensor:
    """``[B, N]`` bool, True for real tasks (padding sits at the end of each row)."""
    if lengths is None:
        return torch.ones(batch, n, dtype=torch.bool)
    return torch.arange(n).unsqueeze(0) < lengths.unsqueeze(1)


class PointerNetwork(nn.Module):
    """The actor. ``forward(start: [B, 2], locs: [B, N, 2], lengths: [B] | None)``."""

    def __init__(self, config: PointerConfig = PointerConfig()):
        super().__init__()
        self.config = config
        h = config.hidden
        self.embed = make_embedding(config)
        self.encoder = nn.LSTM(h, h, batch_first=True)
        self.decoder = nn.LSTMCell(h, h)
        self.glimpses = nn.ModuleList(Attention(h) for _ in range(config.n_glimpses))
        self.pointer = Attention(h)

    def forward(
        self,
        start: torch.Tensor,
        locs: torch.Tensor,
        lengths: torch.Tensor | None = None,
        *,
        decode: str = "sample",
        generator: torch.Generator | None = None,
        return_entropy: bool = False,
    ):
        """Decode one order per row.

        start: ``[B, 2]``, locs: ``[B, N, 2]`` (normalised), lengths: ``[B]`` number of real tasks
        (padding after them) or None (all N real). decode: ``"sample"`` or ``"greedy"``.
        Returns ``actions: [B, N]`` (task indices; ``-1`` after a row's last task) and
        ``log_prob: [B]`` (sum over the row's real steps); with ``return_entropy`` also
        ``entropy: [B]``, the summed entropy of the per-step choice distributions.
        """
        batch, n, _ = locs.shape
        valid = valid_mask(lengths, batch, n)
        e, h_k, (h, c) = encode(self.embed, self.encoder, locs, lengths)
        ref_p = self.pointer.project(h_k)
        ref_g = [g.project(h_k) for g in self.glimpses]
        x = self.embed(start)  # e_0 (eq. 15)
        avail = valid.clone()
        rows = torch.arange(batch)
        actions, log_probs, entropies = [], [], []
        for _ in range(n):
            done = ~avail.any(dim=1)
            # Rows already finished decode a dummy index 0 so softmax never sees all -inf.
            live = avail | (done.unsqueeze(1) & (torch.arange(n) == 0))
            h, c = self.decoder(x, (h, c))
            q = h
            for att, ref in zip(self.glimpses, ref_g):
                q = glimpse(att, q, ref, live)
            u = self.pointer(q, ref_p)
            if self.config.tanh_clip > 0:
                u = self.config.tanh_clip * torch.tanh(u)
            logp = torch.log_softmax(u.masked_fill(~live, float("-inf")), dim=-1)
            if decode == "greedy":
                a = logp.argmax(dim=-1)
            elif decode == "sample":
                a = torch.multinomial(logp.exp(), 1, generator=generator).squeeze(1)
            else:
                raise InputError("decode", f"expected 'sample' or 'greedy', got {decode!r}")
            log_probs.append(logp[rows, a].masked_fill(done, 0.0))
            if return_entropy:
                # masked entries: p = 0 and log p := 0, so neither value nor gradient is NaN
                entropies.append(-(logp.exp() * logp.masked_fill(~live, 0.0)).sum(-1))
            actions.append(a.masked_fill(done, -1))
            avail = avail.clone()
            avail[rows, a] = False
            x = e[rows, a]
        actions, log_prob = torch.stack(actions, 1), torch.stack(log_probs, 1).sum(1)
        if return_entropy:
            return actions, log_prob, torch.stack(entropies, 1).sum(1)
        return actions, log_prob


class Critic(nn.Module):
    """Bello et al.'s critic: predicts the path length of the actor from the instance.

    LSTM encoder over ``[e_0, e_1..e_n]`` (robot start first, so the prediction knows where the
    path begins), ``critic_process`` glimpses starting from ``h_last``, then a 2-layer MLP.
    ``forward(start: [B, 2], locs: [B, N, 2], lengths: [B] | None) -> [B]``.
    """

    def __init__(self, config: PointerConfig = PointerConfig()):
        super().__init__()
        h = config.hidden
        self.embed = make_embedding(config)
        self.encoder = nn.LSTM(h, h, batch_first=True)
        self.process = nn.ModuleList(Attention(h) for _ in range(config.critic_process))
        self.head = nn.Sequential(nn.Linear(h, h), nn.GELU(), nn.Linear(h, 1))

    def forward(self, start: torch.Tensor, locs: torch.Tensor, lengths: torch.Tensor | None = None) -> torch.Tensor:
        x = torch.cat([start.unsqueeze(1), locs], dim=1)
        lens = None if lengths is None else lengths + 1
        _, ref, (q, _) = encode(self.embed, self.encoder, x, lens)
        avail = valid_mask(lens, x.shape[0], x.shape[1])
        for att in self.process:
            q = glimpse(att, q, att.project(ref), avail)
        return self.head(q).squeeze(-1)


def path_length(start: torch.Tensor, locs: torch.Tensor, actions: torch.Tensor, closed: bool = False) -> torch.Tensor:
    """Length of start → tasks in ``actions`` order (→ start if ``closed``). ``[B]``.

    start: ``[B, 2]``, locs: ``[B, N, 2]``, actions: ``[B, N]`` with ``-1`` after the last task.
    """
    real = actions >= 0
    idx = actions.clamp(min=0).unsqueeze(-1).expand(-1, -1, 2)
    ordered = locs.gather(1, idx)
    pts = torch.cat([start.unsqueeze(1), ordered], dim=1)
    legs = (pts[:, 1:] - pts[:, :-1]).norm(dim=-1) * real
    total = legs.sum(1)
    if closed:
        last = (real.sum(1) - 1).clamp(min=0)
        back = (ordered[torch.arange(len(last)), last] - start).norm(dim=-1)
        total = total + back * real.any(1)
    return total


def build(config: PointerConfig, seed: int) -> tuple[PointerNetwork, Critic]:
    """Actor and critic initialised from ``seed`` without touching torch's global RNG state."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        actor = PointerNetwork(config)
        critic = Critic(config)
    return actor, critic


def check_state(module: nn.Module, state: dict, what: str) -> None:
    """Check ``state`` against ``module`` (:func:`learned.kit.checkpoint.check_state`: keys,
    dtypes, shapes, finiteness; a CheckpointError naming the first difference) and load it,
    unless ``module`` lives on the ``meta`` device (a shape check only, see SequencePolicy.load)."""
    from learned.kit.checkpoint import check_state as check

    check(module, state, what)
    own = module.state_dict()
    if own and next(iter(own.values())).is_meta:
        return
    module.load_state_dict(state)


def config_from_dict(data: dict, what: str) -> PointerConfig:
    names = {f.name for f in dataclasses.fields(PointerConfig)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise InputError(what, f"unknown network config fields {unknown}")
    try:
        return PointerConfig(**data)
    except TypeError as exc:  # a field of the wrong type ("hidden": "x")
        raise InputError(what, f"network config: {exc}"[:300]) from None


class SequencePolicy:
    """Inference API: orders one robot's tasks with a trained :class:`PointerNetwork`."""

    def __init__(self, network: PointerNetwork, *, map_size: float = 20.0, return_to_start: bool = False):
        self.network = network.eval()
        self.map_size = float(map_size)
        self.return_to_start = bool(return_to_start)

    @classmethod
    def load(cls, path: str | Path, *, expected: PointerConfig | None = None) -> SequencePolicy:
        """Read a policy file written by :func:`save_policy`; mismatches raise InputError."""
        from learned.kit.checkpoint import read

        path = Path(path)
        data = read(
            path,
            CHECKPOINT_FORMAT,
            {"network": dict, "actor": dict, "map_size": (int, float), "return_to_start": bool},
            what="a sequence policy file",
        )
        config = config_from_dict(data["network"], str(path))
        if expected is not None and expected != config:
            diff = {
                f: (getattr(config, f), getattr(expected, f))
                for f in config.__dataclass_fields__
                if getattr(config, f) != getattr(expected, f)
            }
            raise InputError(
                str(path), f"network config differs from the expected one (field: (checkpoint, expected)) {diff}"
            )
        from learned.kit.checkpoint import load_networks

        network = load_networks(lambda: {"actor": PointerNetwork(config)}, data, ("actor",), f"{path}:")["actor"]
        return cls(network, map_size=data["map_size"], return_to_start=data["return_to_start"])

    def _weights(self) -> dict:
        """Recurrent weights as numpy arrays (cached). The single-instance greedy loop runs in
        numpy because torch's per-op dispatch (~10 µs) dominates at batch 1; the few
        matrix-matrix products per call stay in torch (numpy's BLAS may start threads for
        them, which costs milliseconds on a busy machine)."""
        if getattr(self, "_np", None) is None:
            net = self.network

            def att(a):
                return a.w_q.weight.detach().numpy(), a.w_q.bias.detach().numpy(), a.v.detach().numpy()

            self._np = {
                "w_hh": net.decoder.weight_hh.detach().numpy(),
                "enc_hh": net.encoder.weight_hh_l0.detach().numpy(),
                "glimpses": [att(g) for g in net.glimpses],
                "pointer": att(net.pointer),
            }
        return self._np

    def _greedy_one(self, start: torch.Tensor, locs: torch.Tensor) -> list[int]:
        """Greedy order for one instance; same computation as ``network(decode="greedy")``.

        start: ``[1, 2]``, locs: ``[1, n, 2]`` (normalised).
        """
        net, w = self.network, self._weights()
        enc, dec = net.encoder, net.decoder
        emb = net.embed(torch.cat([start, locs[0]]))  # [n + 1, H]: e_0, e_1..e_n
        hid, n, clip = emb.shape[1], emb.shape[0] - 1, net.config.tanh_clip
        # Input-side gate terms for every step at once; the loops add only W_hh · h.
        enc_x = F.linear(emb[1:], enc.weight_ih_l0, enc.bias_ih_l0 + enc.bias_hh_l0).numpy()
        dec_x = F.linear(emb, dec.weight_ih, dec.bias_ih + dec.bias_hh).numpy()  # row 1 + a: task a
        h, c = np.zeros(hid, np.float32), np.zeros(hid, np.float32)
        h_k = np.empty((n, hid), np.float32)
        for k in range(n):
            h, c = _lstm_step(enc_x[k] + w["enc_hh"] @ h, c, hid)
            h_k[k] = h
        hk_t = torch.from_numpy(h_k)
        refs = [(g.w_ref(hk_t).numpy(), *ws) for g, ws in zip(net.glimpses, w["glimpses"])]
        ref_p = net.pointer.w_ref(hk_t).numpy()
        wq_p, bq_p, v_p = w["pointer"]
        visited = np.zeros(n, dtype=bool)
        x = dec_x[0]
        order = []
        for _ in range(n):
            h, c = _lstm_step(x + w["w_hh"] @ h, c, hid)
            q = h
            for ref, wq, bq, v in refs:
                u = np.tanh(ref + (wq @ q + bq)) @ v
                u[visited] = -np.inf
                p = np.exp(u - u.max())
                q = (p / p.sum()) @ ref
            u = np.tanh(ref_p + (wq_p @ q + bq_p)) @ v_p
            if clip > 0:
                u = clip * np.tanh(u)
            u[visited] = -np.inf
            a = int(np.argmax(u))
            order.append(a)
            visited[a] = True
            x = dec_x[1 + a]
        return order

    @torch.inference_mode()
    def order_many(self, starts, task_xys) -> list[list[int]]:
        """Greedy orders for several robots at once (one allocation round): the batched torch
        decoder (``network(decode="greedy")``) over all robots with two or more tasks, padded,
        instead of one single-instance decode per robot.

        starts: ``[R, 2]``, task_xys: R arrays ``[p_r, 2]`` (map units)."""
        xys = [np.asarray(t, np.float32).reshape(-1, 2) for t in task_xys]
        out = [list(range(len(t))) for t in xys]
        todo = [r for r, t in enumerate(xys) if len(t) > 1]
        if not todo:
            return out
        n = max(len(xys[r]) for r in todo)
        locs = np.zeros((len(todo), n, 2), np.float32)
        for i, r in enumerate(todo):
            locs[i, : len(xys[r])] = xys[r]
        lengths = torch.tensor([len(xys[r]) for r in todo])
        start = torch.as_tensor(np.asarray(starts, np.float32).reshape(-1, 2)[todo]) / self.map_size
        actions, _ = self.network(start, torch.from_numpy(locs) / self.map_size, lengths, decode="greedy")
        for i, r in enumerate(todo):
            out[r] = actions[i, : len(xys[r])].tolist()
        return out

    def length(self, start_xy, task_xy, order) -> float:
        """True (un-normalised) length of ``order`` for this policy's open/closed setting."""
        pts = np.vstack([np.asarray(start_xy, float)[None], np.asarray(task_xy, float)[list(order)]])
        total = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
        if self.return_to_start and len(order):
            total += float(np.linalg.norm(pts[-1] - pts[0]))
        return total

    @torch.inference_mode()
    def order(
        self,
        start_xy,
        task_xy,
        mode: str = "greedy",
        n_samples: int = 16,
        generator: torch.Generator | None = None,
        seed: int = 0,
    ) -> list[int]:
        """Order of the tasks (indices into ``task_xy``).

        start_xy: ``[2]``, task_xy: ``[n, 2]`` in map units. ``mode="greedy"``: argmax decoding.
        ``mode="sample"``: best of ``n_samples`` sampled orders and the greedy one, by true
        length. Sampling uses ``generator`` if given, else a fresh one seeded with ``seed``.
        """
        task = np.asarray(task_xy, dtype=np.float32).reshape(-1, 2)
        n = len(task)
        if n <= 1:
            return list(range(n))
        if mode not in ("greedy", "sample"):
            raise InputError("mode", f"expected 'greedy' or 'sample', got {mode!r}")
        start = torch.as_tensor(np.asarray(start_xy, np.float32).reshape(1, 2)) / self.map_size
        locs = torch.as_tensor(task).unsqueeze(0) / self.map_size
        best = self._greedy_one(start, locs)
        if mode == "greedy":
            return best
        if n_samples < 1:
            raise InputError("n_samples", f"must be >= 1, got {n_samples}")
        if generator is None:
            generator = torch.Generator().manual_seed(seed)
        sampled, _ = self.network(
            start.expand(n_samples, 2), locs.expand(n_samples, n, 2), decode="sample", generator=generator
        )
        candidates = [best] + sampled.tolist()
        lengths = [self.length(start_xy, task, o) for o in candidates]
        return candidates[int(np.argmin(lengths))]


def _lstm_step(gates: np.ndarray, c: np.ndarray, hid: int):
    """One LSTM step from pre-activations ``[4H]`` (torch's gate order i, f, g, o)."""
    sig = 0.5 * (np.tanh(0.5 * gates) + 1.0)  # sigmoid without overflow warnings
    c = sig[hid : 2 * hid] * c + sig[:hid] * np.tanh(gates[2 * hid : 3 * hid])
    return sig[3 * hid :] * np.tanh(c), c


def save_policy(
    path: str | Path, actor: PointerNetwork, *, map_size: float, return_to_start: bool, extra: dict | None = None
) -> None:
    """Write the inference file (actor weights only, plain tensors) atomically."""
    import io

    from mrta_opt.io import write_atomic

    data = {
        "format": CHECKPOINT_FORMAT,
        "network": dataclasses.asdict(actor.config),
        "actor": {k: v.detach().clone() for k, v in actor.state_dict().items()},
        "map_size": float(map_size),
        "return_to_start": bool(return_to_start),
    }
    data.update(extra or {})
    buf = io.BytesIO()
    torch.save(data, buf)
    write_atomic(path, buf.getvalue())
