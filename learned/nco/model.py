"""The ``nco`` network: an attention encoder over task and robot nodes and a robot × task
pointer decoder (torch).

Encoder: one linear embedding per node type (tasks, robots: the type embedding), then
``layers`` transformer layers of multi-head self-attention over all nodes together, so every
layer carries task↔task self-attention and robot↔task cross-attention (and robot↔robot).

Decoder, one step per construction move: for every robot a query from its own embedding,
the embedding of the node it stands at (its start or its last task), the graph embedding and
its state — its remaining capacity per resource and whether it is deployed, **and the fleet's**:
the mean and the largest remaining capacity of the other robots still live, and their share —
so the choice of robot is coordinated (as HCVRP decoders see every vehicle); a masked
multi-head glimpse over the tasks it can still take; then single-head compatibilities with
every task and with an "end" key, plus learned weights on the move's own terms
(:data:`TERMS`), clipped with C·tanh(·/C). One softmax over robots × (tasks ∪ {end}) picks
the move (a 2-D pointer, as 2D-Ptr does for heterogeneous fleets).

Padded batches (instances of different sizes in one batch, as behaviour cloning needs) carry
``task_mask`` / ``robot_mask``: padded nodes are no keys of the encoder's attention and are left
out of the graph mean, so a real node's embedding is the same padded or not.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from learned.nco.features import K_MAX, ROBOT_DIM, TASK_DIM

#: logit clipping C (Kool et al. 2019)
CLIP = 10.0
#: the move terms with a learned weight, in order: the task's reward, the leg's distance cost,
#: the activation cost a first task triggers, the return leg's change on closed routes (all in
#: value units), the leg's length / map size, the share of the other live robots that could
#: take the task, and how much closer the nearest of them stands (clip((alt − own) / S, ±1)).
TERMS = ("reward", "leg_cost", "activation", "return_change", "leg_length", "others_fit", "closer_by")
N_TERMS = len(TERMS)
#: the query's state: own remaining capacity (K_MAX) and deployed flag, the other live robots'
#: mean and largest remaining capacity (K_MAX each) and their share of the fleet
STATE_DIM = 3 * K_MAX + 2


class Encoder(nn.Module):
    def __init__(self, dim: int = 128, layers: int = 3, heads: int = 8, ff: int = 512):
        super().__init__()
        self.task_in = nn.Linear(TASK_DIM, dim)
        self.robot_in = nn.Linear(ROBOT_DIM, dim)
        layer = nn.TransformerEncoderLayer(
            dim, heads, ff, dropout=0.0, activation="relu", batch_first=True, norm_first=False
        )
        self.layers = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)

    def forward(
        self, task: torch.Tensor, robot: torch.Tensor, pad: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``task [B, n, TASK_DIM]``, ``robot [B, m, ROBOT_DIM]`` → ``h_t [B, n, d]``, ``h_r [B, m, d]``;
        ``pad [B, n + m]``: True at padded nodes (never attended to)."""
        n = task.shape[1]
        h = self.layers(torch.cat([self.task_in(task), self.robot_in(robot)], dim=1), src_key_padding_mask=pad)
        return h[:, :n], h[:, n:]


class Decoder(nn.Module):
    def __init__(self, dim: int = 128, heads: int = 8):
        super().__init__()
        self.dim, self.heads = dim, heads
        self.q_robot = nn.Linear(dim, dim, bias=False)
        self.q_node = nn.Linear(dim, dim, bias=False)
        self.q_graph = nn.Linear(dim, dim, bias=False)
        self.q_state = nn.Linear(STATE_DIM, dim)
        self.k_glimpse = nn.Linear(dim, dim, bias=False)
        self.v_glimpse = nn.Linear(dim, dim, bias=False)
        self.out = nn.Linear(dim, dim, bias=False)
        self.k_logit = nn.Linear(dim, dim, bias=False)
        self.k_end = nn.Parameter(torch.zeros(dim))
        self.b_end = nn.Parameter(torch.tensor(-1.0))
        # initial weights make the untrained policy lean toward the best immediate move, the
        # nearest task and the tasks no other robot stands closer to, and away from ending a
        # robot early (m end moves compete with n task moves every step)
        self.terms = nn.Parameter(torch.tensor([2.0, -2.0, -2.0, -2.0, -4.0, 0.0, 1.0]))

    def precompute(
        self, h_t: torch.Tensor, h_r: torch.Tensor, real: torch.Tensor | None = None
    ) -> dict[str, torch.Tensor]:
        """Per-instance projections, computed once per encoding (``[B, ...]``); ``real [B, n + m]``:
        the nodes that are not padding (the graph embedding is their mean)."""
        nodes = torch.cat([h_t, h_r], dim=1)  # node index: tasks 0..n-1, robot starts n..n+m-1
        if real is None:
            graph = nodes.mean(dim=1)
        else:
            w = real.to(nodes.dtype)[..., None]
            graph = (nodes * w).sum(1) / w.sum(1).clamp(min=1.0)
        return {
            "q_robot": self.q_robot(h_r) + self.q_graph(graph)[:, None, :],
            "q_node": self.q_node(nodes),
            "k_glimpse": self.k_glimpse(h_t),
            "v_glimpse": self.v_glimpse(h_t),
            "k_logit": self.k_logit(h_t),
        }

    def prepare(self, pre: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """The projections laid out for :meth:`logits` (keys transposed once, not every step)."""
        b, n, d = pre["k_glimpse"].shape
        h = self.heads
        return {
            "q_robot": pre["q_robot"],
            "q_node": pre["q_node"],
            "k_t": pre["k_glimpse"].view(b, n, h, d // h).permute(0, 2, 3, 1).contiguous(),  # [B, H, dh, n]
            "v": pre["v_glimpse"].view(b, n, h, d // h).transpose(1, 2).contiguous(),  # [B, H, n, dh]
            "kl_t": pre["k_logit"].transpose(1, 2).contiguous(),
        }  # [B, d, n]

    def logits(
        self,
        lay: dict[str, torch.Tensor],
        cur: torch.Tensor,
        state: torch.Tensor,
        fit: torch.Tensor,
        terms: torch.Tensor,
        open_end: torch.Tensor,
    ) -> torch.Tensor:
        """Logits ``[B, N, m, n + 1]`` (last column: end) for N rollouts of each of B instances
        (``lay`` from :meth:`prepare`). ``cur [B, N, m]`` node index each robot stands at,
        ``state [B, N, m, STATE_DIM]``, ``fit [B, N, m, n]`` feasible moves, ``terms [B, N, m,
        n, N_TERMS]``, ``open_end [B, N, m]`` robots that may still end. Masked entries are -inf.
        The N·m robot queries of an instance are one batch of rows against its keys."""
        b, N, m = cur.shape
        n = fit.shape[-1]
        d, h = self.dim, self.heads
        rows = N * m
        node_q = lay["q_node"].gather(1, cur.reshape(b, rows, 1).expand(-1, -1, d)).view(b, N, m, d)
        q = lay["q_robot"][:, None] + node_q + self.q_state(state)  # [B, N, m, d]
        qh = q.reshape(b, rows, h, d // h).transpose(1, 2)  # [B, H, rows, dh]
        score = (qh @ lay["k_t"]) / math.sqrt(d // h)  # [B, H, rows, n]
        f = fit.reshape(b, 1, rows, n)
        gmask = f | ~f.any(-1, keepdim=True)  # rows with no move: attend to all
        att = torch.softmax(score.masked_fill(~gmask, float("-inf")), dim=-1)
        glimpse = self.out((att @ lay["v"]).transpose(1, 2).reshape(b, rows, d))  # [B, rows, d]
        u_task = (glimpse @ lay["kl_t"]).view(b, N, m, n) / math.sqrt(d)
        u_task = u_task + (terms * self.terms).sum(-1)
        u_end = ((glimpse @ self.k_end) / math.sqrt(d) + self.b_end).view(b, N, m)
        u = CLIP * torch.tanh(torch.cat([u_task, u_end[..., None]], dim=-1) / CLIP)
        mask = torch.cat([fit, open_end[..., None]], dim=-1)
        return u.masked_fill(~mask, float("-inf"))


class NcoModel(nn.Module):
    def __init__(self, dim: int = 128, layers: int = 3, heads: int = 8, ff: int = 512):
        super().__init__()
        if dim % heads:
            raise ValueError("dim must be a multiple of heads")
        self.encoder = Encoder(dim, layers, heads, ff)
        self.decoder = Decoder(dim, heads)


def param_groups(model: NcoModel, lr: float, scalar_lr: float) -> list[dict]:
    """Adam groups: the decoder's scalar weights apart from the rest."""
    scalars = [model.decoder.terms, model.decoder.b_end]
    ids = {id(p) for p in scalars}
    return [
        {"params": [p for p in model.parameters() if id(p) not in ids], "lr": lr},
        {"params": scalars, "lr": scalar_lr},
    ]
