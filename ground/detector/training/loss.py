"""The YOLOv7 training loss and its target assignment.

Assignment, per image: every target proposes candidate predictions on each level (the cell it
falls in and the two nearest neighbouring cells, for each anchor whose shape is within a factor
``anchor_t`` of the target's); then each target keeps its ``k`` cheapest candidates, where ``k``
is the sum of its ten best IoUs (at least 1) and the cost is the classification loss plus three
times ``-log IoU``; a candidate wanted by several targets goes to the cheapest one.

Loss: ``1 - CIoU`` for the boxes of assigned predictions; objectness BCE against the (detached)
IoU for assigned predictions and 0 elsewhere, weighted per level; class BCE when there is more
than one class. The sum is multiplied by the batch size, as in the official training.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from ground.detector.model.head import DetectHead


@dataclass(frozen=True)
class LossWeights:
    """Gains of the three terms (before the level / size / class-count scaling of ``scaled``)."""

    box: float = 0.05
    obj: float = 1.0
    cls: float = 0.5
    anchor_t: float = 4.0
    balance: tuple[float, ...] = (4.0, 1.0, 0.4)
    iou_ratio: float = 1.0
    label_smoothing: float = 0.0

    def scaled(self, *, levels: int, num_classes: int, image_size: int) -> LossWeights:
        """The gains as the official training scales them for the level count, classes and size."""
        k = 3.0 / levels
        return LossWeights(self.box * k, self.obj * (image_size / 640) ** 2 * k,
                           self.cls * num_classes / 80 * k, self.anchor_t, self.balance,
                           self.iou_ratio, self.label_smoothing)


def xywh_to_xyxy(b: torch.Tensor) -> torch.Tensor:
    half = b[..., 2:4] / 2
    return torch.cat((b[..., :2] - half, b[..., :2] + half), -1)


def box_iou(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Pairwise IoU of ``(n, 4)`` and ``(m, 4)`` corner boxes: ``(n, m)``."""
    area_a = (a[:, 2] - a[:, 0]).clamp(min=0) * (a[:, 3] - a[:, 1]).clamp(min=0)
    area_b = (b[:, 2] - b[:, 0]).clamp(min=0) * (b[:, 3] - b[:, 1]).clamp(min=0)
    lt = torch.max(a[:, None, :2], b[None, :, :2])
    rb = torch.min(a[:, None, 2:], b[None, :, 2:])
    inter = (rb - lt).clamp(min=0).prod(2)
    return inter / (area_a[:, None] + area_b[None, :] - inter + 1e-9)


def complete_iou(p: torch.Tensor, t: torch.Tensor, eps: float = 1e-7) -> torch.Tensor:
    """CIoU of matching rows of two ``(n, 4)`` centre-size boxes."""
    p1, p2 = p[:, :2] - p[:, 2:] / 2, p[:, :2] + p[:, 2:] / 2
    t1, t2 = t[:, :2] - t[:, 2:] / 2, t[:, :2] + t[:, 2:] / 2
    inter = (torch.min(p2, t2) - torch.max(p1, t1)).clamp(min=0).prod(1)
    wp, hp = p[:, 2], p[:, 3] + eps
    wt, ht = t[:, 2], t[:, 3] + eps
    union = wp * hp + wt * ht - inter + eps
    iou = inter / union
    cw_ch = torch.max(p2, t2) - torch.min(p1, t1)
    c2 = (cw_ch ** 2).sum(1) + eps
    rho2 = ((p[:, :2] - t[:, :2]) ** 2).sum(1)
    v = (4 / math.pi ** 2) * (torch.atan(wt / ht) - torch.atan(wp / hp)) ** 2
    with torch.no_grad():
        alpha = v / (v - iou + (1 + eps))
    return iou - (rho2 / c2 + v * alpha)


_OFFSETS = torch.tensor([[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]], dtype=torch.float32) * 0.5


@dataclass
class _Assigned:
    """Assigned predictions of one level: batch, anchor, row, column, targets and anchors."""

    b: torch.Tensor
    a: torch.Tensor
    gj: torch.Tensor
    gi: torch.Tensor
    targets: torch.Tensor   # (n, 6): image, class, cx, cy, w, h (normalised)
    anchors: torch.Tensor   # (n, 2) grid cells


class YoloV7Loss:
    """``loss(maps, targets, input_hw) -> (total, (box, obj, cls))`` for a :class:`DetectHead`.

    ``targets`` is ``(n, 6)``: image index in the batch, class, then centre x, centre y, width,
    height normalised to the input.
    """

    def __init__(self, head: DetectHead, weights: LossWeights = LossWeights()) -> None:
        self.head = head
        self.w = weights
        if len(weights.balance) != head.nl:
            raise ValueError(f"balance needs {head.nl} entries, got {len(weights.balance)}")
        self.bce = nn.BCEWithLogitsLoss()
        self.cls_pos = 1.0 - 0.5 * weights.label_smoothing
        self.cls_neg = 0.5 * weights.label_smoothing

    # -- candidates -------------------------------------------------------------------
    def _candidates(self, maps: list[torch.Tensor], targets: torch.Tensor) -> list[_Assigned]:
        dev = targets.device
        na, nt = self.head.na, targets.shape[0]
        out = []
        ai = torch.arange(na, device=dev, dtype=targets.dtype).view(na, 1).repeat(1, nt)
        all_t = torch.cat((targets.repeat(na, 1, 1), ai[:, :, None]), 2)  # (na, nt, 7)
        off = _OFFSETS.to(dev, targets.dtype)
        for i, p in enumerate(maps):
            ny, nx = p.shape[2], p.shape[3]
            anchors = self.head.anchors[i].to(targets.dtype)
            gain = torch.tensor([1, 1, nx, ny, nx, ny, 1], device=dev, dtype=targets.dtype)
            t = all_t * gain
            if nt:
                r = t[:, :, 4:6] / anchors[:, None]
                keep = torch.max(r, 1 / r).max(2)[0] < self.w.anchor_t
                t = t[keep]
                gxy = t[:, 2:4]
                gxi = gain[[2, 3]] - gxy
                j, k = ((gxy % 1 < 0.5) & (gxy > 1)).T
                l, m = ((gxi % 1 < 0.5) & (gxi > 1)).T
                sel = torch.stack((torch.ones_like(j), j, k, l, m))
                t = t.repeat((5, 1, 1))[sel]
                offsets = (torch.zeros_like(gxy)[None] + off[:, None])[sel]
            else:
                t = t.view(-1, 7)[:0]
                offsets = torch.zeros((0, 2), device=dev, dtype=targets.dtype)
            gij = (t[:, 2:4] - offsets).long()
            gi = gij[:, 0].clamp(0, nx - 1)
            gj = gij[:, 1].clamp(0, ny - 1)
            a = t[:, 6].long()
            out.append(_Assigned(t[:, 0].long(), a, gj, gi, t[:, :6] / gain[:6], anchors[a]))
        return out

    # -- dynamic-k matching -------------------------------------------------------------
    @torch.no_grad()
    def assign(self, maps: list[torch.Tensor], targets: torch.Tensor, input_hw: tuple[int, int]) -> list[_Assigned]:
        cands = self._candidates(maps, targets)
        h, w = input_hw
        scale = torch.tensor([w, h, w, h], device=targets.device, dtype=targets.dtype)
        kept: list[list[tuple[torch.Tensor, torch.Tensor]]] = [[] for _ in maps]
        batch = maps[0].shape[0]
        for img in range(batch):
            gt = targets[targets[:, 0] == img]
            if gt.shape[0] == 0:
                continue
            level_ids, rows, boxes, logits = [], [], [], []
            for i, (c, p) in enumerate(zip(cands, maps)):
                idx = torch.nonzero(c.b == img).view(-1)
                if idx.numel() == 0:
                    continue
                ps = p[c.b[idx], c.a[idx], c.gj[idx], c.gi[idx]].float()
                grid = torch.stack((c.gi[idx], c.gj[idx]), 1).to(ps.dtype)
                stride = self.head.strides[i]
                pxy = (ps[:, :2].sigmoid() * 2 - 0.5 + grid) * stride
                pwh = (ps[:, 2:4].sigmoid() * 2) ** 2 * c.anchors[idx].to(ps.dtype) * stride
                level_ids.append(torch.full_like(idx, i))
                rows.append(idx)
                boxes.append(torch.cat((pxy, pwh), 1))
                logits.append(ps)
            if not rows:
                continue
            level = torch.cat(level_ids)
            row = torch.cat(rows)
            pbox = xywh_to_xyxy(torch.cat(boxes))
            ps = torch.cat(logits)
            tbox = xywh_to_xyxy(gt[:, 2:6] * scale)
            iou = box_iou(tbox, pbox)                       # (ngt, ncand)
            n_cand = iou.shape[1]
            top = torch.topk(iou, min(10, n_cand), dim=1)[0]
            ks = top.sum(1).int().clamp(min=1)
            nc = self.head.num_classes
            gt_cls = nn.functional.one_hot(gt[:, 1].long(), nc).float()[:, None, :].expand(-1, n_cand, -1)
            prob = (ps[:, 5:].sigmoid() * ps[:, 4:5].sigmoid()).sqrt().clamp(1e-6, 1 - 1e-6)
            prob = prob[None].expand(gt.shape[0], -1, -1)
            cls_cost = nn.functional.binary_cross_entropy_with_logits(
                torch.log(prob / (1 - prob)), gt_cls, reduction="none").sum(-1)
            cost = cls_cost + 3.0 * -torch.log(iou + 1e-8)
            matching = torch.zeros_like(cost)
            for g in range(gt.shape[0]):
                k = int(min(int(ks[g]), n_cand))
                matching[g, torch.topk(cost[g], k, largest=False)[1]] = 1.0
            contested = matching.sum(0) > 1
            if contested.any():
                best = cost[:, contested].argmin(0)
                matching[:, contested] = 0.0
                matching[best, contested.nonzero().view(-1)] = 1.0
            fg = matching.sum(0) > 0
            gt_of = matching[:, fg].argmax(0)
            level_fg, row_fg = level[fg], row[fg]
            for i in range(len(maps)):
                sel = level_fg == i
                if sel.any():
                    kept[i].append((row_fg[sel], gt[gt_of[sel]]))
        return self._gather(cands, kept, targets)

    @staticmethod
    def _gather(cands: list[_Assigned], kept: list[list[tuple[torch.Tensor, torch.Tensor]]],
                targets: torch.Tensor) -> list[_Assigned]:
        out = []
        for c, parts in zip(cands, kept):
            if not parts:
                e = torch.zeros(0, dtype=torch.long, device=targets.device)
                out.append(_Assigned(e, e, e, e, targets[:0], c.anchors[:0]))
                continue
            rows = torch.cat([r for r, _ in parts])
            tgts = torch.cat([t for _, t in parts])
            out.append(_Assigned(c.b[rows], c.a[rows], c.gj[rows], c.gi[rows], tgts, c.anchors[rows]))
        return out

    # -- loss -----------------------------------------------------------------------------
    def __call__(self, maps: list[torch.Tensor], targets: torch.Tensor,
                 input_hw: tuple[int, int]) -> tuple[torch.Tensor, torch.Tensor]:
        if targets.ndim != 2 or targets.shape[1] != 6:
            raise ValueError(f"targets must be (n, 6) [image, class, cx, cy, w, h], got {tuple(targets.shape)}")
        if len(maps) != self.head.nl:
            raise ValueError(f"expected {self.head.nl} maps, got {len(maps)}")
        dev = maps[0].device
        targets = targets.to(dev, torch.float32)
        assigned = self.assign(maps, targets, input_hw)
        lbox = torch.zeros((), device=dev)
        lobj = torch.zeros((), device=dev)
        lcls = torch.zeros((), device=dev)
        for i, (p, asg) in enumerate(zip(maps, assigned)):
            tobj = torch.zeros(p.shape[:4], device=dev, dtype=p.dtype)
            n = asg.b.shape[0]
            if n:
                ps = p[asg.b, asg.a, asg.gj, asg.gi].float()
                grid = torch.stack((asg.gi, asg.gj), 1).float()
                pxy = ps[:, :2].sigmoid() * 2 - 0.5
                pwh = (ps[:, 2:4].sigmoid() * 2) ** 2 * asg.anchors.float()
                ny, nx = p.shape[2], p.shape[3]
                tbox = asg.targets[:, 2:6] * torch.tensor([nx, ny, nx, ny], device=dev, dtype=torch.float32)
                tbox = torch.cat((tbox[:, :2] - grid, tbox[:, 2:]), 1)
                iou = complete_iou(torch.cat((pxy, pwh), 1), tbox)
                lbox = lbox + (1.0 - iou).mean()
                r = self.w.iou_ratio
                tobj[asg.b, asg.a, asg.gj, asg.gi] = ((1.0 - r) + r * iou.detach().clamp(0)).to(tobj.dtype)
                if self.head.num_classes > 1:
                    t = torch.full_like(ps[:, 5:], self.cls_neg)
                    t[torch.arange(n, device=dev), asg.targets[:, 1].long()] = self.cls_pos
                    lcls = lcls + self.bce(ps[:, 5:], t)
            lobj = lobj + self.bce(p[..., 4].float(), tobj.float()) * self.w.balance[i]
        lbox = lbox * self.w.box
        lobj = lobj * self.w.obj
        lcls = lcls * self.w.cls
        bs = maps[0].shape[0]
        total = (lbox + lobj + lcls) * bs
        return total, torch.stack((lbox, lobj, lcls)).detach()
