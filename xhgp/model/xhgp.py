"""XHGP: GRU encoders -> two heterogeneous attention layers -> traversal policy -> sampled traversals ->
path attention -> latent-variable decoder -> k-means into K modes with probabilities.

Input: a (batched) heterograph from `build_heterograph`. Every random draw (start nodes, traversals, z,
k-means initialisation) comes from the per-sample `SampleStreams` passed to `forward`, one stream per graph,
so a graph's outputs depend on that graph and its stream only, never on the rest of the batch. (Training may
pass one `torch.Generator` instead: per-graph streams are then spawned from it.)
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass

import torch
from torch import nn
from torch_geometric.data import HeteroData

from xhgp.data.scene import Scene
from xhgp.errors import UserError
from xhgp.graph import build_heterograph
from xhgp.graph_batch import node_graphs
from xhgp.graph_schema import (
    AGENT_SHAPE,
    EDGE_TYPES,
    FOCAL_INDEX,
    LANE,
    LANE_SHAPE,
    PEDESTRIAN,
    PROX,
    SUCC,
    V2L,
    V2V,
    VEHICLE,
)
from xhgp.model.car_following import CarFollowingDecoder, leader_agents, with_motion
from xhgp.model.config import LEADER_DECODERS, ModelConfig
from xhgp.model.decoder import LatentDecoder, PathAttention
from xhgp.model.encoders import MaskedGRUEncoder, encode_jointly
from xhgp.model.hetero_attention import HeteroAttentionLayer
from xhgp.model.in_the_way import PathLeaders, SceneGeometry, WhoLeads, first_in_the_way, scene_geometry
from xhgp.model.interaction import interaction_loss
from xhgp.model.kmeans import cluster_modes, cluster_sums
from xhgp.model.lane_gap_fill import fill_lane_gaps
from xhgp.model.lane_gaps import bridge_lane_gaps
from xhgp.model.off_lane import DEFAULT_MARGIN_M, RoadReference, off_lane_loss
from xhgp.model.path_geometry import path_polylines
from xhgp.model.policy import TraversalPolicy, behaviour_cloning_loss
from xhgp.model.rowwise import one_blas_thread
from xhgp.model.sampler import (
    UniqueTraversals,
    option_table,
    sample_traversals,
    start_nodes,
    unique_traversals,
)
from xhgp.model.stop_calibration import StopHead, leader_features, stop_weights
from xhgp.model.streams import SampleStreams
from xhgp.model.vehicle_messages import (
    last_frames,
    on_own_lanes,
    reachable_lanes,
    silenced_edges,
    vehicles_aside,
    vehicles_behind_focal,
)
from xhgp.model.yielding_decoder import RECORDED_TRAFFIC_IDM, HoldRule, LeaderHeads, YieldingDecoder


@dataclass
class ModelOutput:
    """A batch's outputs. modes [B, K, 12, 2] agent frame (m); probabilities [B, K]; edge_log_p [E] over the
    batch's succ + prox edges (`policy_edges` [2, E]); goal_log_p [N_lanes]; traversals [B, S, T] (-1 past
    the goal) and `paths`, the same de-duplicated with counts; attention per layer {"object": {edge type:
    [E_t]}, "type": {node type: [N, 1 + R]}}; path_weights [U, T] the focal agent's attention over each
    distinct path's nodes (mean over heads); latents [B * S, latent] the decoder's z; assignment [B, S] each
    sampled trajectory's mode. (The last three let an explanation hold the decoder fixed.) nodes: the GRU
    encoders' output (`XHGP.encode_nodes`), which an explanation reuses."""

    modes: torch.Tensor
    probabilities: torch.Tensor
    edge_log_p: torch.Tensor
    goal_log_p: torch.Tensor
    policy_edges: torch.Tensor
    traversals: torch.Tensor
    paths: UniqueTraversals
    attention: list[dict]
    path_weights: torch.Tensor | None = None
    latents: torch.Tensor | None = None
    assignment: torch.Tensor | None = None
    trajectories: torch.Tensor | None = None  # [B, S, 12, 2] every sampled trajectory (the modes' input)
    nodes: tuple | None = None
    leaders: PathLeaders | None = None  # [U] each path's first agent in the way (leader decoders, stop head)
    stop_logits: torch.Tensor | None = None  # [U] logit of each path's P(stopped at 6 s) (stop_calibration)


@dataclass
class Encoded:
    """The encoder's and the policy's outputs for a batch (what decoding needs)."""

    enc: dict[str, torch.Tensor]
    focal_enc: torch.Tensor  # [B, 2h]
    attention: list[dict]
    lane_batch: torch.Tensor  # [N_lanes] graph of each lane node
    num_graphs: int
    policy_edges: torch.Tensor  # [2, E] succ then prox
    edge_log_p: torch.Tensor
    goal_log_p: torch.Tensor
    nodes: tuple  # `encode_nodes`' output: the encoders before any message passing
    geometry: SceneGeometry | None = None  # the raw positions the car-following decoder reads


class XHGP(nn.Module):
    """The heterogeneous-graph motion predictor: encoders, attention, traversal policy and decoder."""

    def __init__(self, config: ModelConfig = ModelConfig()) -> None:  # noqa: B008 (a frozen dataclass)
        super().__init__()
        self.config = config
        h = config.hidden
        self.lane_encoder = MaskedGRUEncoder(LANE_SHAPE[1], 16, h)
        self.agent_encoder = MaskedGRUEncoder(AGENT_SHAPE[1] + 1, 16, h)  # + vehicle/pedestrian flag
        self.focal_encoder = MaskedGRUEncoder(AGENT_SHAPE[1], 16, h)
        self.layers = nn.ModuleList(
            HeteroAttentionLayer(h, EDGE_TYPES, (LANE, VEHICLE)) for _ in range(config.layers)
        )
        self.policy = TraversalPolicy(2 * h, h, h)
        self.path_attention = PathAttention(
            2 * h, h, config.path_attention, config.path_heads, config.max_steps
        )
        decoder = {"car_following": CarFollowingDecoder, "yielding": YieldingDecoder}.get(
            config.decoder, LatentDecoder
        )
        options = {}  # the IDM decoders'
        encoding = h if config.leader_motion == "predicted" else None  # the leaders' motion predicted
        if config.decoder == "car_following":
            options["residual_m"] = (config.residual_along_m, config.residual_across_m)
            if config.longitudinal == "acceleration":
                options["acceleration_residual"] = config.residual_acceleration_mps2
            options["agent_encoding"] = encoding
            options["walker_ahead"] = config.leader_sees_walkers
        if config.decoder == "yielding":
            resume = (
                RECORDED_TRAFFIC_IDM["max_acceleration"] if config.yielding_resume == "accelerate" else None
            )
            options["hold"] = HoldRule(config.yielding_cap, resume, config.leader_waits_for_walkers)
            options["leaders"] = LeaderHeads(
                encoding,
                config.leader_spread,
                config.leader_uncertainty,
                config.leader_sees_walkers,
                config.decoder_sees_leaders,
                config.decoder_sees_controls,
                config.leader_sees_attribute,
            )
        self.decoder = decoder(config.path_attention + 2 * h, config.latent, **options)
        if config.stop_calibration:
            self.stop_head = StopHead(config.path_attention + 2 * h)

    # --- encoding ----------------------------------------------------------------------------------------
    def encode_nodes(
        self, x: dict[str, torch.Tensor], masks: dict[str, torch.Tensor], focal: torch.Tensor
    ) -> tuple[dict[str, torch.Tensor], torch.Tensor]:
        """The GRU encoders: (node encodings per type [N_t, h], focal history encoding [B, h]). They do not
        depend on the edges, so an explanation computes them once."""
        lanes = x[LANE].view(-1, *LANE_SHAPE)
        agents = [x[nt].view(-1, *AGENT_SHAPE) for nt in (VEHICLE, PEDESTRIAN)]
        flags = [torch.full_like(seq[..., :1], flag) for seq, flag in zip(agents, (0.0, 1.0), strict=True)]
        lane_enc, both, target = encode_jointly(  # one recursion (row-exact: as if encoded apart)
            [
                (self.lane_encoder, lanes, masks[LANE]),
                (
                    self.agent_encoder,  # vehicles and pedestrians, told apart by the flag
                    torch.cat([torch.cat(agents), torch.cat(flags)], -1),
                    torch.cat([masks[VEHICLE], masks[PEDESTRIAN]]),
                ),
                (self.focal_encoder, x[VEHICLE].view(-1, *AGENT_SHAPE)[focal], masks[VEHICLE][focal]),
            ]
        )
        enc = {LANE: lane_enc}
        enc[VEHICLE], enc[PEDESTRIAN] = both.split([agents[0].shape[0], agents[1].shape[0]])
        return enc, target

    def encode(
        self,
        x: dict[str, torch.Tensor],
        edge_index: dict,
        masks: dict[str, torch.Tensor],
        focal: torch.Tensor,
        edge_weight: dict | None = None,
        nodes: tuple | None = None,
    ) -> tuple[dict[str, torch.Tensor], torch.Tensor, list[dict], tuple]:
        """x: 2-D node features per type; masks per type; focal: [B] vehicle index of each graph's focal agent;
        edge_weight: optional per-edge-type message weights (explanations); nodes: `encode_nodes`' output,
        when already computed.

        Returns (node encodings per type, focal encoding [B, 2h], attention per layer, `encode_nodes`' output).
        """
        nodes = nodes if nodes is not None else self.encode_nodes(x, masks, focal)
        enc, target = nodes
        attention = []
        for layer in self.layers:
            new, att = layer(enc, edge_index, edge_weight)
            if self.config.residual:
                new = {nt: new[nt] + enc[nt] if nt in layer.node_types else new[nt] for nt in new}
            enc = new
            attention.append(att)
        return enc, torch.cat([target, enc[VEHICLE][focal]], -1), attention, nodes

    # --- the stages of a forward ---------------------------------------------------------------------------
    def encode_batch(
        self,
        batch: HeteroData,
        edge_weight: dict | None = None,
        nodes: tuple | None = None,
        policy: bool = True,
    ) -> Encoded:
        """Encoders, attention layers and the traversal policy of a (batched) heterograph. An edge type with a
        boolean `message_mask` [E] passes messages only along its True edges (the policy still traverses every
        lane edge): that is how an explanation's edges are removed; the config's message rules remove more
        (`messages_kept`). Full-size `edge_weight`s are cut to the edges kept."""
        num_graphs = int(batch.num_graphs) if hasattr(batch, "num_graphs") else 1
        lane_batch = node_graphs(batch[LANE])
        focal = _focal_vehicles(batch)
        x = {nt: batch[nt].x for nt in (LANE, VEHICLE, PEDESTRIAN)}
        masks = {nt: batch[nt].mask for nt in (LANE, VEHICLE, PEDESTRIAN)}
        edge_index = {et: batch[et].edge_index for et in EDGE_TYPES}
        keep = self.messages_kept(batch)
        messages = {et: ei[:, keep[et]] if et in keep else ei for et, ei in edge_index.items()}
        if edge_weight is not None:
            edge_weight = {et: w[keep[et]] if et in keep else w for et, w in edge_weight.items()}
        enc, focal_enc, attention, nodes = self.encode(x, messages, masks, focal, edge_weight, nodes)
        for et, kept in keep.items():  # removed edges report attention 0, so edges keep their positions
            for layer in attention:
                alpha = layer["object"][et]
                layer["object"][et] = alpha.new_zeros((kept.shape[0], *alpha.shape[1:])).index_put(
                    (kept,), alpha
                )
        policy_edges = torch.cat([batch[SUCC].edge_index, batch[PROX].edge_index], 1)
        edge_type = torch.cat(
            [
                torch.zeros(batch[SUCC].edge_index.shape[1], dtype=torch.long),
                torch.ones(batch[PROX].edge_index.shape[1], dtype=torch.long),
            ]
        ).to(policy_edges.device)
        edge_log_p = goal_log_p = None  # `policy=False`: a caller that only decodes kept traversals
        if policy:
            edge_log_p, goal_log_p = self.policy(focal_enc[lane_batch], enc[LANE], policy_edges, edge_type)
        geometry = None
        if self.config.decoder in LEADER_DECODERS or self.config.stop_calibration:
            geometry = scene_geometry(
                x[LANE],
                masks[LANE],
                lane_batch,
                [(x[nt], masks[nt], node_graphs(batch[nt])) for nt in (VEHICLE, PEDESTRIAN)],
                focal,
                _agent_attributes(batch, self.config.leader_sees_attribute),
            )
        return Encoded(
            enc,
            focal_enc,
            attention,
            lane_batch,
            num_graphs,
            policy_edges,
            edge_log_p,
            goal_log_p,
            nodes,
            geometry,
        )

    def prepared(self, scene: Scene, graph: HeteroData | None = None) -> tuple[Scene, HeteroData]:
        """One sample as this model reads it: (its Scene, its graph - built from the Scene when None) with,
        under `fill_lane_gaps`, the bridged gaps filled with lane nodes in both (`lane_gap_fill`; the Scene
        then names them), then `prepared_graph`. `predict_samples` and `FrozenSample.of` call it before
        batching; a prepared sample is its own preparation."""
        cfg = self.config
        if cfg.fill_lane_gaps:
            scene, graph = fill_lane_gaps(
                scene, graph, cfg.bridge_lane_gaps_m, cfg.bridge_lost_turns, cfg.fill_lost_start
            )
        elif graph is None:
            graph = build_heterograph(scene)
        return scene, self.prepared_graph(graph)

    def prepared_graph(self, graph: HeteroData) -> HeteroData:
        """One sample's graph as this model reads it: with `bridge_lane_gaps_m`, the gaps lost lane nodes left
        bridged (`lane_gaps.bridge_lane_gaps`); otherwise `graph` itself. `prepared` calls it,
        `augment_perception` does the same for training batches (training's validation forwards take the
        packed graphs as they are); a prepared graph is its own preparation."""
        gap = self.config.bridge_lane_gaps_m
        return bridge_lane_gaps(graph, gap, self.config.bridge_lost_turns) if gap > 0 else graph

    def messages_kept(self, batch: HeteroData) -> dict[tuple[str, str, str], torch.Tensor]:
        """{edge type: [E_t] bool} the edges of a (batched) heterograph that pass messages, for the edge types
        that lose some: those off an explanation's `message_mask`, those from vehicles behind the focal car
        (`silence_vehicles_behind`), from vehicles to lanes they are not on (`vehicles_join_own_lanes`) and
        from standing vehicles to vehicles when they stand on no lane the focal car can reach
        (`silence_standing_vehicles_aside`; all three in `vehicle_messages`). An explainer that masks messages
        masks these edges only."""
        keep = {et: batch[et].message_mask for et in EDGE_TYPES if "message_mask" in batch[et]}
        cfg = self.config
        if not (
            cfg.silence_vehicles_behind or cfg.vehicles_join_own_lanes or cfg.silence_standing_vehicles_aside
        ):
            return keep
        vehicles, lanes = batch[VEHICLE], batch[LANE]
        frame, observed = last_frames(vehicles.x, vehicles.mask)
        position = frame[:, :2]
        focal = _focal_vehicles(batch)

        def also(et: tuple[str, str, str], kept: torch.Tensor) -> None:
            keep[et] = keep[et] & kept if et in keep else kept

        if cfg.silence_vehicles_behind:
            behind = vehicles_behind_focal(position, observed, node_graphs(vehicles), focal)
            for et, kept in silenced_edges({et: batch[et].edge_index for et in EDGE_TYPES}, behind).items():
                also(et, kept)
        if cfg.vehicles_join_own_lanes or cfg.silence_standing_vehicles_aside:
            poses = lanes.x.view(-1, *LANE_SHAPE)[..., :2]
            own = on_own_lanes(batch[V2L].edge_index, position, poses, lanes.mask, focal)
            if cfg.vehicles_join_own_lanes:
                also(V2L, own)
            if cfg.silence_standing_vehicles_aside:
                starts = start_nodes(lanes.init, node_graphs(lanes), len(focal))
                reach = reachable_lanes(starts, batch[SUCC].edge_index, cfg.max_steps - 1)
                aside = vehicles_aside(batch[V2L].edge_index, own, reach, frame[:, 2], observed, focal)
                also(V2V, ~aside[batch[V2V].edge_index[0]])
        return keep

    def decode(
        self, e: Encoded, paths: UniqueTraversals, z: torch.Tensor, samples: int
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Trajectories [B, S, 12, 2] of the sampled traversals `paths` with latents z [B * S, latent], and the
        path attention [U, T]."""
        traj, weights, _, _ = self.decode_with_leaders(e, paths, z, samples)
        return traj, weights

    def decode_with_leaders(
        self, e: Encoded, paths: UniqueTraversals, z: torch.Tensor, samples: int
    ) -> tuple[torch.Tensor, torch.Tensor, PathLeaders | None, torch.Tensor | None]:
        """`decode`, the first agent in the way of each path (None for the paper's decoder without the stop
        head) and the stop head's logits [U] (None without it)."""
        device = e.enc[LANE].device
        path_graph = paths.graph.to(device)
        sequences = paths.sequences.to(device)
        ctx, weights = self.path_attention(
            e.focal_enc, e.enc[LANE], sequences, path_graph, e.lane_batch.to(device)
        )
        contexts = torch.cat([ctx, e.focal_enc[path_graph]], -1)  # one row per distinct path
        sample_path = paths.inverse.flatten().to(device)
        leaders = polylines = focal_speed = None
        if e.geometry is not None:
            g = e.geometry
            control = g.lane_control if self.config.decoder_sees_controls else None
            polylines = path_polylines(g.lane_poses, g.lane_mask, sequences, self.max_path_length_m, control)
            cfg = self.config
            waits = cfg.leader_waits_for_walkers
            who = WhoLeads(
                binding=cfg.follow in ("binding", "queue"),
                queue=cfg.follow == "queue",
                walkers=cfg.leader_sees_walkers or waits,
                walkers_past_the_end=waits,
                vehicle_beyond_walker=waits,
            )
            leaders = first_in_the_way(g, sequences, path_graph, polylines, who)
            focal_speed = g.focal_speed[path_graph]
            if self.config.leader_motion == "predicted":
                encodings = self.leader_encodings(e, leaders)
                offset = self.decoder.walker_ahead(leaders) if self.config.leader_sees_walkers else None
                if self.config.leader_sees_attribute:
                    seen = self.decoder.leader_attribute(leaders, g.agent_attribute)
                    offset = seen if offset is None else offset + seen
                motion = self.decoder.leader_motion(encodings, leaders, focal_speed, offset)
                std = None
                if self.config.leader_uncertainty:
                    std = self.decoder.leader_uncertainty(encodings, leaders, focal_speed)
                leaders = with_motion(leaders, motion, std)
        if self.config.decoder in LEADER_DECODERS:
            traj = self.decoder(contexts, sample_path, z, polylines, leaders, focal_speed)
        else:
            traj = self.decoder(contexts, sample_path, z)
        stop_logits = None
        if self.config.stop_calibration:
            features = leader_features(leaders, focal_speed, contexts.shape[0])
            stop_logits = self.stop_head(contexts, features)
        traj = traj.view(e.num_graphs, samples, self.decoder.horizon, 2)
        return traj, weights, leaders, stop_logits

    @staticmethod
    def leader_encodings(e: Encoded, leaders: PathLeaders) -> torch.Tensor:
        """[U, L, h] the encoding after message passing of each path's leaders (`leader_agents`; zeros where a
        path has none): vehicles then pedestrians, as the leaders index them."""
        agents = torch.cat([e.enc[VEHICLE], e.enc[PEDESTRIAN]])
        index = leader_agents(leaders)
        found = (index >= 0).unsqueeze(-1)
        return torch.where(found, agents[index.clamp(min=0)], torch.zeros_like(agents[:1]))

    @property
    def max_path_length_m(self) -> float:
        """How far a path's polyline is resampled: its nodes' poses and a straight run beyond (m)."""
        return float(self.config.max_steps * LANE_SHAPE[0] + 100)

    # --- the whole forward ---------------------------------------------------------------------------------
    def forward(
        self, batch: HeteroData, streams: SampleStreams | torch.Generator, samples: int | None = None
    ) -> ModelOutput:
        """Modes, probabilities, traversals and attention of every graph of `batch`, sampled from `streams`
        (`samples` traversals each, default the config's)."""
        cfg = self.config
        samples = samples or (cfg.samples_train if self.training else cfg.samples_eval)
        num_graphs = int(batch.num_graphs) if hasattr(batch, "num_graphs") else 1
        if isinstance(streams, torch.Generator):
            streams = SampleStreams.spawn(streams, num_graphs)
        if len(streams) != num_graphs:
            raise ValueError(f"{len(streams)} random streams for a batch of {num_graphs} graphs")
        # eval: every product is row-exact on one MKL thread; holding that once saves setting it per product
        with nullcontext() if self.training else one_blas_thread():
            return self._forward(batch, streams, samples, num_graphs)

    def _forward(
        self, batch: HeteroData, streams: SampleStreams, samples: int, num_graphs: int
    ) -> ModelOutput:
        cfg = self.config
        e = self.encode_batch(batch)
        dest, prob = option_table(e.enc[LANE].shape[0], e.policy_edges, e.edge_log_p, e.goal_log_p)
        seq, _ = sample_traversals(
            batch[LANE].init, e.lane_batch, num_graphs, dest, prob, samples, cfg.max_steps, streams
        )
        paths = unique_traversals(seq)  # on the CPU, like the sampling; the model's tensors may be elsewhere
        z = streams.normal(samples, self.decoder.latent).view(num_graphs * samples, -1)
        traj, path_weights, leaders, stop_logits = self.decode_with_leaders(e, paths, z, samples)
        seeding = streams.uniform(cfg.modes)
        modes, probs, assign = cluster_modes(
            traj, cfg.modes, cfg.kmeans_iterations, seeding, cfg.probabilities, return_assignment=True
        )
        if stop_logits is not None:  # each mode's probability: its samples' calibrated weights
            sample_path = paths.inverse.flatten().to(traj.device)
            weights = stop_weights(traj, sample_path, stop_logits, stop_logits.shape[0])
            probs = cluster_sums(weights.unsqueeze(-1), assign, cfg.modes)[0].squeeze(-1) / samples
        return ModelOutput(
            modes,
            probs,
            e.edge_log_p,
            e.goal_log_p,
            e.policy_edges,
            seq,
            paths,
            e.attention,
            path_weights,
            z,
            assign,
            traj,
            e.nodes,
            leaders,
            stop_logits,
        )


def _focal_vehicles(batch: HeteroData) -> torch.Tensor:
    """[B] the vehicle index of each graph's focal agent in a (batched) heterograph."""
    vehicles = batch[VEHICLE]
    ptr = vehicles.ptr if "ptr" in vehicles else torch.tensor([0, vehicles.num_nodes])
    return ptr[:-1] + FOCAL_INDEX


def _agent_attributes(batch: HeteroData, wanted: bool) -> torch.Tensor | None:
    """[A] long the attribute code of the batch's vehicles then pedestrians (`agent_attributes`), when the
    model reads it (`wanted`); None otherwise."""
    if not wanted:
        return None
    if any("attribute" not in batch[nt] for nt in (VEHICLE, PEDESTRIAN) if batch[nt].num_nodes):
        raise UserError(
            "model.leader_sees_attribute reads each agent's nuScenes attribute, which this graph lacks: "
            "build it again with this xhgp (`xhgp extract`, `xhgp cf training-data`)"
        )
    codes = [
        batch[nt].attribute if batch[nt].num_nodes else torch.zeros(0, dtype=torch.long)
        for nt in (VEHICLE, PEDESTRIAN)
    ]
    return torch.cat(codes).to(batch[VEHICLE].x.device)


def min_ade_loss(modes: torch.Tensor, future: torch.Tensor) -> torch.Tensor:
    """min over K of the average displacement error, mean over the batch. modes [B, K, 12, 2]; future [B, 12, 2]."""
    return (modes - future[:, None]).norm(dim=-1).mean(-1).min(-1).values.mean()


def training_loss(
    model_out: ModelOutput,
    batch: HeteroData,
    bc_weight: float = 0.5,
    interaction_weight: float = 0.0,
    off_lane_weight: float = 0.0,
    road: RoadReference | None = None,
    off_lane_margin_m: float = DEFAULT_MARGIN_M,
) -> tuple[torch.Tensor, dict]:
    """min-ADE over the K modes + bc_weight x behaviour cloning + interaction_weight x the interaction term
    (every sampled trajectory against the other agents' known futures, model/interaction.py) +
    off_lane_weight x the off-lane term (every sampled trajectory's distance beyond the margin from the lanes
    of `road`, the batch's lanes before perception augmentation, model/off_lane.py), and the parts for
    logging."""
    num_graphs = model_out.modes.shape[0]
    visited = torch.cat([batch[SUCC].visited, batch[PROX].visited])
    bc = behaviour_cloning_loss(
        model_out.edge_log_p, model_out.goal_log_p, visited, batch[LANE].goal, num_graphs
    )
    ade = min_ade_loss(model_out.modes, batch.y)
    loss = ade + bc_weight * bc
    parts = {"min_ade": ade.item(), "bc": bc.item()}
    if interaction_weight:
        overlap = interaction_loss(model_out.trajectories, batch)
        loss = loss + interaction_weight * overlap
        parts["interaction"] = overlap.item()
    if off_lane_weight:
        if road is None:
            raise ValueError("off_lane_weight needs the road reference of the un-augmented batch")
        off_lane = off_lane_loss(model_out.trajectories, road, off_lane_margin_m)
        loss = loss + off_lane_weight * off_lane
        parts["off_lane"] = off_lane.item()
    return loss, parts
