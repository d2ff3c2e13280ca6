"""The "gated" arm (issue 29, item 6): the own-task ActAdd arm's vector, layer and γ (those chosen for ActAdd on
the validation seeds), applied only to the samples whose contrast coordinate at that layer says perturbed
(wamsep.Gated: per sample and per denoising step; the threshold from the dump's clean samples of the source task
at false-positive rate arm["fpr"], the direction their mean contrast mean(neg) - mean(pos)). The dump pools the
action tokens, as the steering hooks do. arm: {"kind": "gated", "perturbation", "source", "layer", "gamma",
"dump": the capture's dump, "fpr"}."""
import wamsep


def controller(arm, bases):
    """(controller, on_chunk(hooks, k)) for cells.controller."""
    actadd = wamsep.ActAdd.from_bases(bases, perturbation=arm["perturbation"], task=arm["source"], layers=[arm["layer"]],
                                      gamma=arm["gamma"])
    gated = wamsep.Gated.from_dump(actadd, arm["dump"], perturbation=arm["perturbation"], task=arm["source"],
                                   layers=[arm["layer"]], fpr=arm["fpr"])
    return gated, lambda hooks, k: hooks.rollout()
