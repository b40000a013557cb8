"""One object per prompt from a *semantic* segmenter: instance selection and colour attributes.

The embedded segmenter answers a prompt with the union of every object it refers to (its training
target, :meth:`SegmentationSample.target`): "ball" in a scene of three balls gives three blobs. A
task slot, though, is one object expert, so the scene model must see one object per prompt (the
paper's language segmenter returns its best-scoring box, one instance). :class:`InstanceSelector`
wraps a semantic segmenter and keeps one connected component per prompt:

- a prompt with a colour word ("red ball") is answered from the *category's* mask (asked by its
  default phrasing, "ball") joined with its own: the component whose median colour is most probably
  the prompted one under a :class:`ColourModel` (Gaussians over CIELAB fitted on training renders) is
  kept, if that probability reaches ``min_colour_posterior``, less any smaller touching object of
  another colour; where no component's median has the colour (instances that touch merge into one),
  the pixels are classified one by one; nothing of the colour means the prompt matched nothing.
  The network's own colour conditioning is weak among instances of one category (on the multi-object
  trials "red ball" segments all three balls), while the category masks are good, so the attribute
  is read from the pixels;
- a prompt without one keeps the component of highest mean probability where the segmenter gives
  per-pixel probabilities (the embedded one does; the paper's language segmenter keeps its
  best-scoring box), else the largest: on pick_to_bowl "ball" also lights up a cube or cylinder
  beside the ball, and the largest component is then often the distractor (BENCHMARKS.md,
  "Instance selection and colour words"). Components under ``min_part_fraction`` of the largest
  are fragments and never chosen, as for colour prompts;
- for a category whose objects show as separate pieces (the vocabulary's ``pieces``: a wall either
  side of its opening), a colour prompt keeps every component of the colour and a bare prompt every
  component: one object, in pieces.

Backends that already return one instance (the oracle's actor, grounded-sam's best box) are not
wrapped (:func:`one_per_prompt`).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from langcompo.config import Config, check
from langcompo.segment.base import SegmentationResult, Segmenter
from langcompo.segment.vocabulary import PromptSpec, Vocabulary, shared_vocabulary

# The version of the rule that picks one object per prompt. Numbers measured with the embedded
# segmenter depend on it as on its weights, so a sweep measures a job's embedded numbers again when
# either differs (langcompo.evaluate.jobs). 2: fragments are never a bare prompt's object. 3: a
# colour prompt's category by its default phrasing; objects of other colours touching its object cut off.
SELECTION_VERSION = 3


@dataclass
class InstanceConfig(Config):
    """Instance selection. ``min_pixels``: smaller components are noise, never kept."""

    min_pixels: int = 6  # components with fewer pixels are noise, never an object
    erode: int = 1  # pixels trimmed off a component's border before reading its colour (edges blend)
    min_colour_posterior: float = 0.25  # a component "has" the prompted colour above this posterior
    # Prompts naming different colours of one category share out its objects (InstanceSelector._share):
    # an object goes to the offered colour it is likeliest under, if that colour is among its
    # ``contrast_rank`` likeliest names of the whole vocabulary.
    contrast_rank: int = 3
    # Parts of a colour prompt's region smaller than this fraction of its largest component are
    # fragments (a shaded edge the prompt's mask split off an object), never an object of their own.
    min_part_fraction: float = 0.2

    def validate(self) -> None:
        check(self.min_pixels >= 1, "min_pixels must be >= 1")
        check(self.erode >= 0, "erode must be >= 0")
        check(0.0 < self.min_colour_posterior < 1.0, "min_colour_posterior must be in (0, 1)")
        check(self.contrast_rank >= 1, "contrast_rank must be >= 1")
        check(0.0 <= self.min_part_fraction < 1.0, "min_part_fraction must be in [0, 1)")


def components(mask: np.ndarray, min_pixels: int) -> list[np.ndarray]:
    """bool [H, W] -> its 8-connected components of at least ``min_pixels``, largest first."""
    n, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    parts = [labels == k for k in range(1, n)]
    return sorted((p for p in parts if p.sum() >= min_pixels), key=lambda p: -int(p.sum()))


def _lab(rgb: np.ndarray) -> np.ndarray:
    """uint8 [..., 3] RGB -> float CIELAB [..., 3] (L in 0..100)."""
    lab = cv2.cvtColor(rgb.reshape(-1, 1, 3).astype(np.uint8), cv2.COLOR_RGB2LAB).reshape(
        -1, 3).astype(np.float32)
    lab[:, 0] *= 100.0 / 255.0
    lab[:, 1:] -= 128.0
    return lab.reshape(rgb.shape)


def median_lab(image: np.ndarray, part: np.ndarray, erode: int = 1) -> np.ndarray | None:
    """CIELAB [3] of the median colour of ``image`` [H, W, 3] under ``part`` (its border trimmed
    by ``erode`` pixels, where colours blend with the background); None if nothing is left."""
    core = part
    if erode:
        trimmed = cv2.erode(part.astype(np.uint8), np.ones((3, 3), np.uint8), iterations=erode).astype(bool)
        core = trimmed if trimmed.sum() >= 4 else part
    if not core.any():
        return None
    return _lab(np.median(image[core].reshape(-1, 3), axis=0).astype(np.uint8)[None])[0]


@dataclass
class ColourModel:
    """Colour names from rendered pixels: one Gaussian per vocabulary colour over CIELAB medians.

    Rendered colours are not the nominal ones (lighting desaturates and brightens them: a nominal
    blue [40, 70, 200] renders about [111, 143, 208], nearer to nominal grey), so the Gaussians are
    fitted on the objects of the segmenter's training renders (:func:`fit_colour_model`).
    names: C colour words; means: [C, 3]; covariances: [C, 3, 3].
    """

    names: list[str]
    means: np.ndarray
    covariances: np.ndarray

    def loglik(self, lab: np.ndarray) -> np.ndarray:
        """Log-likelihood of each colour name's Gaussian (up to a constant): CIELAB [..., 3] -> [..., C]."""
        d = lab[..., None, :] - self.means  # [..., C, 3]
        inv = np.linalg.inv(self.covariances)  # [C, 3, 3]
        spread = 0.5 * np.log(np.linalg.det(self.covariances))  # [C]
        return -0.5 * np.einsum("...ci,cij,...cj->...c", d, inv, d) - spread

    def posterior(self, lab: np.ndarray) -> np.ndarray:
        """Probabilities of each colour name (equal priors): CIELAB [..., 3] -> [..., C]."""
        loglik = self.loglik(lab)
        p = np.exp(loglik - loglik.max(axis=-1, keepdims=True))
        return p / p.sum(axis=-1, keepdims=True)

    def to_json(self) -> dict:
        return {"names": self.names, "means": self.means.tolist(), "covariances": self.covariances.tolist()}

    @classmethod
    def from_json(cls, data: dict) -> ColourModel:
        return cls(list(data["names"]), np.asarray(data["means"], np.float64),
                   np.asarray(data["covariances"], np.float64))

    @classmethod
    def nominal(cls, colours: dict[str, tuple[int, int, int]], spread: float = 15.0) -> ColourModel:
        """The prior before fitting: each nominal colour with an isotropic spread (CIELAB units)."""
        names = list(colours)
        means = _lab(np.asarray([colours[n] for n in names], np.uint8)).astype(np.float64)
        return cls(names, means, np.tile(np.eye(3) * spread**2, (len(names), 1, 1)))


def fit_colour_model(samples, vocabulary: Vocabulary, erode: int = 1, ridge: float = 4.0) -> ColourModel:
    """Fit a :class:`ColourModel` on labelled renders (``SegmentationSample``s): each object's median
    CIELAB colour, grouped by its colour name; ``ridge`` is added to every covariance's diagonal.
    A name with fewer than 5 objects keeps its nominal prior."""
    found: dict[str, list[np.ndarray]] = {n: [] for n in vocabulary.colours}
    for sample in samples:
        for mask, colour in zip(sample.masks, sample.colours):
            lab = median_lab(sample.image, mask, erode)
            if lab is not None and colour in found:
                found[colour].append(lab)
    prior = ColourModel.nominal(vocabulary.colours)
    means, covs = prior.means.copy(), prior.covariances.copy()
    for c, name in enumerate(prior.names):
        x = np.asarray(found[name])
        if len(x) >= 5:
            means[c], covs[c] = x.mean(axis=0), np.cov(x.T) + np.eye(3) * ridge
    return ColourModel(prior.names, means, covs)


def colour_accuracy(model: ColourModel, samples, erode: int = 1) -> float:
    """Fraction of the objects in ``samples`` whose colour name the model gets right."""
    hits = []
    for sample in samples:
        for mask, colour in zip(sample.masks, sample.colours):
            lab = median_lab(sample.image, mask, erode)
            if lab is not None and colour in model.names:
                hits.append(model.names[int(np.argmax(model.posterior(lab)))] == colour)
    return float(np.mean(hits)) if hits else float("nan")


class InstanceSelector:
    """A :class:`Segmenter` that answers each prompt with one object of a semantic segmenter's mask."""

    def __init__(self, base: Segmenter, vocabulary: Vocabulary | None = None,
                 config: InstanceConfig | None = None):
        self.base = base
        self.vocabulary = vocabulary or getattr(base, "vocabulary", None) or shared_vocabulary()
        self.config = config or InstanceConfig()
        self.colours = getattr(base, "colours", None) or ColourModel.nominal(self.vocabulary.colours)

    def _colour_part(self, image: np.ndarray, region: np.ndarray, colour: str,
                     pieces: bool = False) -> np.ndarray | None:
        """The object of ``colour`` in ``region`` (bool [H, W], the category's mask), or None;
        ``pieces``: the category's objects show as separate pieces, and every one of the colour is kept.

        Components first, each named by its median colour (robust to shading); if none has the
        colour, instances that touch may have merged into one component, so the region's pixels
        are classified one by one and the largest connected patch of the colour is kept. Neither
        may be a fragment (``min_part_fraction`` of the region's largest component): in a trial
        scene the edge of a grey box, split off by the prompt's mask and shaded greyer than the
        box, had been kept as the grey box.
        """
        if not region.any():
            return None
        c, least = self.colours.names.index(colour), self.config.min_colour_posterior
        parts = self._objects(components(region, self.config.min_pixels))
        if not parts:
            return None
        smallest = self.config.min_part_fraction * int(parts[0].sum())
        scored = [(float(self.colours.posterior(lab)[c]), k) for k, p in enumerate(parts)
                  if (lab := median_lab(image, p, self.config.erode)) is not None]
        score, best = max(scored, default=(0.0, -1))
        if pieces and score >= least:
            return np.logical_or.reduce([parts[k] for sc, k in scored if sc >= least])
        if score >= least:
            return self._without_others(image, parts[best], c)
        pixels = np.zeros_like(region)
        pixels[region] = self.colours.posterior(_lab(image[region]))[:, c] >= least  # [N] per pixel
        pixels = cv2.morphologyEx(pixels.astype(np.uint8), cv2.MORPH_OPEN,
                                  np.ones((3, 3), np.uint8)).astype(bool)
        patches = components(pixels, self.config.min_pixels)
        return patches[0] if patches and patches[0].sum() >= smallest else None

    def segment(self, image: np.ndarray, prompts: list[str]) -> SegmentationResult:
        specs = [self.vocabulary.parse(p) for p in prompts]
        coloured = [i for i, s in enumerate(specs) if s is not None and s.colour in self.colours.names]
        # each colour prompt's category by its default phrasing: "grey tray" is the grey one of the
        # boxes, and "tray" alone, a kind, is found far less surely than "box"
        bare = [self.vocabulary.default_prompt(specs[i].category) for i in coloured]
        both = self.base.segment(image, list(prompts) + bare)  # one pass: the prompts, then their categories
        n = len(prompts)
        result = SegmentationResult(both.masks[:n], both.scores[:n], both.found[:n],
                                    None if both.probabilities is None else both.probabilities[:n])
        masks, found, scores = result.masks.copy(), result.found.copy(), result.scores.copy()
        ambiguous: list[str | None] = [None] * n
        regions = {i: masks[i] | both.masks[n + k] for k, i in enumerate(coloured)}  # prompt's | category's
        shared = self._share(image, regions, specs)
        for i in range(n):
            if i in coloured:  # the category's objects, ranked by how well they have the colour
                j = n + coloured.index(i)
                part = shared.get(i)
                if part is None:
                    taken = np.zeros_like(masks[i])
                    for other in shared.values():
                        taken |= other
                    part = self._colour_part(image, regions[i] & ~taken, specs[i].colour,
                                             specs[i].category in self.vocabulary.pieces)
                parts = [] if part is None else [part]
                scores[i] = max(scores[i], both.scores[j])
            else:
                # without the fragments: a speck of a few sure pixels beside a wall's edge outranked
                # Wall Avoidance's goal disc, whose soft rim lowers its mean probability
                parts = self._objects(components(masks[i], self.config.min_pixels)) if found[i] else []
                if parts and specs[i] is not None and specs[i].category in self.vocabulary.pieces:
                    parts = [np.logical_or.reduce(parts)]  # the object's pieces, together
                ambiguous[i] = self._ambiguity(prompts[i], specs[i], parts)
                if ambiguous[i] is not None:
                    parts = []
                # the object the segmenter is surest of, larger first on ties
                elif result.probabilities is not None:
                    parts.sort(key=lambda p, prob=result.probabilities[i]: -float(prob[p].mean()))
            found[i] = bool(parts)
            masks[i] = parts[0] if parts else np.zeros_like(masks[i])
        return SegmentationResult(masks=masks, scores=np.where(found, scores, 0.0).astype(np.float32),
                                  found=found, probabilities=result.probabilities,
                                  ambiguous=tuple(ambiguous) if any(ambiguous) else None)

    def _without_others(self, image: np.ndarray, part: np.ndarray, c: int) -> np.ndarray:
        """``part`` (bool [H, W], a component of colour ``c`` by its median) without the objects of other
        colours that touch it: patches of pixels not of the colour, at least ``min_part_fraction`` of
        the part, whose own median is not of the colour either. In a trial scene the mask of "green
        box" joined the grey tray touching it, and its box centre lay between the two."""
        least, cfg = self.config.min_colour_posterior, self.config
        other = np.zeros_like(part)
        other[part] = self.colours.posterior(_lab(image[part]))[:, c] < least  # [N] per pixel
        other = cv2.morphologyEx(other.astype(np.uint8), cv2.MORPH_OPEN,
                                 np.ones((3, 3), np.uint8)).astype(bool)
        smallest = cfg.min_part_fraction * int(part.sum())
        foreign = [q for q in components(other, cfg.min_pixels) if q.sum() >= smallest
                   and (lab := median_lab(image, q, cfg.erode)) is not None
                   and self.colours.posterior(lab)[c] < least]
        if not foreign:
            return part
        rest = components(part & ~np.logical_or.reduce(foreign), cfg.min_pixels)
        return rest[0] if rest else part

    def _objects(self, parts: list[np.ndarray]) -> list[np.ndarray]:
        """``parts`` (components, largest first) without the fragments: those under
        ``min_part_fraction`` of the largest."""
        if not parts:
            return []
        smallest = self.config.min_part_fraction * int(parts[0].sum())
        return [p for p in parts if p.sum() >= smallest]

    def _share(self, image: np.ndarray, regions: dict[int, np.ndarray],
               specs: list[PromptSpec | None]) -> dict[int, np.ndarray]:
        """Objects for prompts that name different colours of one category ("the red cube", "the green
        cube", "the blue cube"): prompt index -> its object (bool [H, W]), for the prompts it settles.

        Colour words are coarse and relative: beside a green and a blue cube, an orange-red one is
        "the red cube" though the colour model names it orange first. So each object of the
        category's masks is named by the likeliest of the colours the prompts offer, if that colour
        is among its ``contrast_rank`` likeliest names at all (a blue object is never "the green
        one"), and each prompt takes the object of its colour it fits best. A prompt no object
        fits is left to :meth:`_colour_part`, which applies the absolute rule.
        """
        groups: dict[str, list[int]] = {}
        for i in regions:
            groups.setdefault(specs[i].category, []).append(i)  # type: ignore[union-attr]
        out: dict[int, np.ndarray] = {}
        for category, members in groups.items():
            offered = [self.colours.names.index(specs[i].colour) for i in members]  # type: ignore[union-attr]
            if len(members) < 2 or len(set(offered)) < len(offered):
                continue
            region = np.logical_or.reduce([regions[i] for i in members])
            kept = self._objects(components(region, self.config.min_pixels))
            named: dict[int, list[tuple[float, int]]] = {}  # offered colour -> its (log-likelihood, part)s
            for k, part in enumerate(kept):
                lab = median_lab(image, part, self.config.erode)
                if lab is None:
                    continue
                loglik = self.colours.loglik(lab)  # [C]
                name = max(offered, key=lambda c, ll=loglik: ll[c])
                if int((loglik > loglik[name]).sum()) < self.config.contrast_rank:
                    named.setdefault(name, []).append((float(loglik[name]), k))
            for i, c in zip(members, offered):
                if c in named:  # the part of the colour it fits best; every one for an object in pieces
                    pieces = named[c] if category in self.vocabulary.pieces else [max(named[c])]
                    out[i] = np.logical_or.reduce([kept[k] for _, k in pieces])
        return out

    def _ambiguity(self, prompt: str, spec: PromptSpec | None, parts: list[np.ndarray]) -> str | None:
        """Why a prompt naming a kind of its category ("glass", "mug", "playing card") cannot be
        answered where several objects of the category are in view (``parts``, its components without
        the fragments): this segmenter knows categories, not kinds, so which of them the words mean is
        unknown (None where that does not arise).

        A bare category noun ("cup") means any of them and takes the one the segmenter is surest of.
        """
        if spec is None or spec.colour is not None:
            return None
        phrase = " ".join(prompt.lower().split())
        if phrase == self.vocabulary.default_prompt(spec.category) or len(parts) < 2:
            return None
        return (f"{prompt!r} could be any of the {len(parts)} {spec.category} objects in view: "
                f"name one by its colour (e.g. 'red {phrase}')")


def one_per_prompt(segmenter: Segmenter) -> Segmenter:
    """``segmenter`` wrapped in an :class:`InstanceSelector` if its masks are semantic (unions)."""
    if getattr(segmenter, "semantic", False) and not isinstance(segmenter, InstanceSelector):
        return InstanceSelector(segmenter)
    return segmenter
