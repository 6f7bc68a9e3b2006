"""Rows of the segment tables from one demo's segmentation and examples."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pyarrow as pa

from pipeline import schemas
from pipeline.core import examples as ex
from pipeline.core import layout_segmentation as ls
from pipeline.core import taskspace as ts
from pipeline.core.geometry import BLOCKS
from pipeline.core.modes import Quirks
from pipeline.core.segmentation import Rejected, Segmentation, segment_trial
from pipeline.demos import Demo, LayoutDemo


class Columns:
    """Column-wise accumulator of one table: `add` blocks of rows, then `table`."""

    def __init__(self, schema: pa.Schema):
        self.schema = schema
        self._cols: dict[str, list] = defaultdict(list)
        self._is_list = [(f.name, pa.types.is_list(f.type)) for f in schema]
        self.rows = 0

    def add(self, n: int, **values) -> None:
        """Append n rows; scalars are repeated, arrays must have length n."""
        for name, is_list in self._is_list:
            v = values[name]
            if isinstance(v, np.ndarray | list | tuple) and not (is_list and n == 1):
                self._cols[name].extend(list(v))
            else:
                self._cols[name].extend([v] * n)
        self.rows += n

    def table(self) -> pa.Table:
        arrays = [pa.array(self._cols[f.name], type=f.type) for f in self.schema]
        return pa.Table.from_arrays(arrays, schema=self.schema)


def new_tables(mode: str = "reference") -> dict[str, Columns]:
    return {name: Columns(schema) for name, schema in schemas.segment_tables(mode).items()}


def add_demo(tables: dict[str, Columns], demo: Demo, quirks: Quirks) -> None:
    """Segment one demo in one mode and append its rows to every table."""
    keys = {"participant": demo.participant, "trial": demo.trial}
    row = {name: None for name in schemas.DEMOS.names}
    row.update(
        keys,
        handedness=demo.handedness,
        status="rejected",
        mirrored=quirks.mirror_left_handed and demo.handedness == "left",
    )
    rejected = demo.rejected
    if demo.inp is not None:
        row["n_samples"] = len(demo.inp.hand)
        try:
            seg = segment_trial(demo.inp, quirks)
            scene = demo.inp.scene
            path = ex.path_examples(seg, scene, quirks)
            directions = ex.direction_examples(seg, scene, demo.final_positions, quirks)
        except Rejected as exc:
            rejected = exc
    if rejected is not None:
        row.update(reason_code=rejected.code, reason=str(rejected))
        tables["demos"].add(1, **row)
        return
    row.update(_demo_fields(seg, scene, directions, path[1]), status="segmented")
    tables["demos"].add(1, **row)
    _add_keypoints(tables["keypoints"], keys, seg, demo.inp)
    gap = ex.gap_examples(seg, scene)
    if gap is not None:
        f, labels = gap
        tables["examples_gap"].add(
            8,
            **keys,
            gap=np.arange(1, 9),
            label=labels,
            **dict(zip(ts.GAP_FEATURES, f.T, strict=True)),
        )
    obj = ex.object_examples(seg, scene)
    if obj is not None:
        f, labels = obj
        tables["examples_object"].add(
            6,
            **keys,
            object_index=np.arange(1, 7),
            object=list(scene.names),
            label=labels,
            **dict(zip(ts.OBJECT_FEATURES, f.T, strict=True)),
        )
    _add_directions(tables["examples_direction"], keys, directions)
    features, labels = path
    ii, jj = np.meshgrid(np.arange(1, 8), np.arange(1, 8), indexing="ij")
    tables["examples_path"].add(
        49,
        **keys,
        i=ii.ravel(),
        j=jj.ravel(),
        label=labels.ravel(),
        **dict(zip(ts.PATH_FEATURES, features.reshape(49, 4).T, strict=True)),
    )
    _add_arm(tables["examples_arm"], keys, *ex.arm_examples(seg, quirks))


def _add_directions(cols: Columns, keys: dict, directions) -> None:
    for d in directions:
        cols.add(
            1,
            **keys,
            object=d.obj,
            hand_dir=d.hand_dir,
            target_dir=d.target_dir,
            label=d.label,
            overlaps_block=d.overlaps_any_block,
            **{f"free_{b}": float(v) for b, v in zip(BLOCKS, d.free, strict=True)},
        )


def _add_arm(cols: Columns, keys: dict, cur, dist, direction, nxt) -> None:
    n = len(direction)
    cols.add(
        n,
        **keys,
        k=np.arange(1, n + 1),
        cur_sh=cur[:, 0],
        cur_el=cur[:, 1],
        dist_x=dist[:, 0],
        dist_z=dist[:, 1],
        dir=direction,
        next_sh=nxt[:, 0],
        next_el=nxt[:, 1],
    )


def _demo_fields(seg: Segmentation, scene: ts.Scene, directions, path_labels) -> dict:
    by_obj = {d.obj: d.label for d in directions}
    fields = {
        "goal": seg.goal,
        "interaction": f"[{seg.interaction[0]} {seg.interaction[1]}]",
        "gap_flags_go": [int(v) for v in seg.gap_flags],
        "moved_objects": list(seg.moved),
        "n_keypoints": len(seg.keypoints),
        "l_se": seg.lengths.l_se,
        "l_eh": seg.lengths.l_eh,
    }
    i, j = np.argwhere(path_labels)[0] + 1
    fields.update(path_i=int(i), path_j=int(j))
    for r in (1, 2):
        moved = [m for m in seg.moved if (scene.names.index(m) < 3) == (r == 1)]
        if seg.interaction[r - 1]:
            event = next(e for e in seg.pick_push if e.obj == moved[0])
            fields.update(
                {
                    f"row{r}_kind": "object",
                    f"row{r}_object": moved[0],
                    f"row{r}_direction": by_obj[moved[0]],
                    f"row{r}_interaction": event.kind,
                }
            )
        else:
            fields.update({f"row{r}_kind": "gap", f"row{r}_gap": seg.selected_gaps[r - 1]})
        fields[f"row{r}_object_arm"] = seg.moved_by_arm[r - 1]
        fields[f"row{r}_object_geometry"] = seg.moved_by_geometry[r - 1]
    return fields


def _add_keypoints(cols: Columns, keys: dict, seg: Segmentation, inp) -> None:
    kps = seg.keypoints
    samples = np.array([k.sample for k in kps])
    hand = inp.hand[samples]
    config = np.array([k.config for k in kps])
    disp = np.array([k.displacement for k in kps])
    cols.add(
        len(kps),
        **keys,
        k=np.arange(len(kps)),
        kind=[k.kind for k in kps],
        row=[k.row for k in kps],
        element=[k.element for k in kps],
        sample=samples,
        time=inp.time[samples],
        hand_x=hand[:, 0],
        hand_z=hand[:, 1],
        theta_sh=config[:, 0],
        theta_el=config[:, 1],
        direction=[k.direction for k in kps],
        disp_x=disp[:, 0],
        disp_z=disp[:, 1],
    )


def add_layout_demo(tables: dict[str, Columns], demo: LayoutDemo) -> None:
    """Segment one demo in the generalised model and append its rows to every table."""
    keys = {"participant": demo.participant, "trial": demo.trial}
    row = {name: None for name in schemas.LAYOUT_DEMOS.names}
    row.update(keys, block=demo.block, handedness=demo.handedness, status="rejected")
    row["mirrored"] = demo.handedness == "left"
    rejected = demo.rejected
    if demo.inp is not None:
        row["n_samples"] = len(demo.inp.hand)
        try:
            seg = ls.segment(demo.inp)
            scene = demo.inp.scene
            directions = ls.direction_examples(seg, scene, demo.final_positions)
        except Rejected as exc:
            rejected = exc
    if rejected is not None:
        row.update(reason_code=rejected.code, reason=str(rejected))
        tables["demos"].add(1, **row)
        return
    row.update(
        status="segmented",
        goal=seg.goal,
        rows=scene.rows,
        row_depths=[float(v) for v in scene.row_v],
        decisions=list(seg.decisions),
        elements=[
            scene.names[e] if d == "object" else f"gap {e + 1}"
            for d, e in zip(seg.decisions, seg.elements, strict=True)
        ],
        moved_objects=[scene.names[k] for k in seg.moved],
        through_obstacle=list(seg.through_obstacle),
        n_keypoints=len(seg.keypoints),
        l_se=seg.lengths.l_se,
        l_eh=seg.lengths.l_eh,
    )
    tables["demos"].add(1, **row)
    _add_keypoints(tables["keypoints"], keys, seg, demo.inp)
    gap = ls.gap_examples(seg, scene)
    if gap is not None:
        f, labels = gap
        tables["examples_gap"].add(
            len(labels),
            **keys,
            gap=np.arange(1, len(labels) + 1),
            label=labels,
            **dict(zip(ts.GAP_FEATURES, f.T, strict=True)),
        )
    obj = ls.object_examples(seg, scene)
    if obj is not None:
        index, f, labels = obj
        tables["examples_object"].add(
            len(labels),
            **keys,
            object_index=index + 1,
            object=[scene.names[k] for k in index],
            label=labels,
            **dict(zip(ts.OBJECT_FEATURES, f.T, strict=True)),
        )
    _add_directions(tables["examples_direction"], keys, directions)
    for features, labels in ls.path_examples(seg, scene):
        n1, n2 = labels.shape
        ii, jj = np.meshgrid(np.arange(1, n1 + 1), np.arange(1, n2 + 1), indexing="ij")
        tables["examples_path"].add(
            n1 * n2,
            **keys,
            i=ii.ravel(),
            j=jj.ravel(),
            label=labels.ravel(),
            **dict(zip(ts.PATH_FEATURES, features.reshape(-1, 4).T, strict=True)),
        )
    _add_arm(tables["examples_arm"], keys, *ls.arm_examples(seg))
