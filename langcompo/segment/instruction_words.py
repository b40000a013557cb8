"""Word tables of the instruction parser (:mod:`langcompo.segment.instruction`).

Kept apart from the rules so that a word a user types and the parser misses is added in one
place. Words are lower-case; multi-word entries are matched as whole phrases. The nouns of the
vocabulary's categories come from ``prompts/vocabulary.yaml`` (the segmenter's training phrasings)
and are not repeated here: :data:`EXTRA_NOUNS` only adds what it lacks, including the categories
that have no vocabulary entry (the drawer's cabinet and carton, the paper tasks' platform, wall
and goal), so every category a task spec names has nouns.
"""

from __future__ import annotations

# Removed before parsing, longest first: politeness, modals and the speaker's framing.
FILLER = (
    "would you please", "could you please", "can you please", "will you please", "would you mind",
    "do you mind", "would you kindly", "could you kindly", "i want you to", "i would like you to",
    "i'd like you to", "id like you to", "i need you to", "i'd like", "i would like", "i want", "i need",
    "we need", "go ahead and", "make sure to", "make sure you", "be so kind as to", "if you would",
    "if you could", "if you can", "if possible", "thank you", "hey robot", "for me", "could you", "can you",
    "can u", "would you", "will you", "you should", "you can", "you could", "you need to", "you must",
    "try to", "let's", "lets", "needs to", "need to", "has to", "have to", "ought to", "is to",
    "please", "pls", "plz", "kindly", "thanks", "now", "just", "carefully", "gently", "quickly",
    "slowly", "then", "next", "after that", "afterwards", "finally", "first", "also", "hey", "ok", "okay",
    "cheers", "right away", "as well",
)
# Verbs of moving, reaching and stacking, with their common forms; a verb not listed here is
# still found by its place in the clause (:func:`langcompo.segment.instruction._is_verb`).
_VERB_STEMS = (
    "put", "place", "drop", "move", "set", "toss", "throw", "stick", "lay", "carry", "bring", "transfer",
    "take", "grab", "pick", "lift", "get", "stack", "insert", "slide", "deposit", "load",
    "pop", "open", "pull", "shift", "relocate", "deliver", "reach", "touch", "navigate", "head", "go",
    "travel", "approach", "stow", "nest", "push", "tuck", "fit", "rest", "leave", "park",
    "store", "plop", "raise", "hoist", "grasp", "seize", "fetch", "hold", "collect", "retrieve",
    "send", "guide", "steer", "arrange", "build", "dump", "release", "lower", "return",
    "make", "let", "pass", "come", "nudge", "slip", "sit", "balance", "drive", "hover",
)
_VERB_FORMS = {
    "goes", "went", "gone", "going", "should", "must", "belongs", "belong", "be", "is", "are", "will", "gets",
    "got", "put", "putting", "set", "setting", "dropped", "dropping", "placed", "placing", "moved", "moving",
    "lowered", "stacking", "stacked", "taking", "took", "picking", "picked", "tossing", "brought", "carried",
    "carrying", "lifted", "lifting", "shifted", "delivered", "reached", "reaching", "touched", "lay", "laid",
    "stood", "grabbed", "held", "sits", "rests", "up", "down", "back", "over", "away", "onward", "ahead",
}
VERBS = frozenset(_VERB_STEMS) | frozenset(s + "s" for s in _VERB_STEMS) | _VERB_FORMS
# Verbs whose object is neither moved nor a target: it is assigned by its kind alone.
OPEN_VERBS = frozenset({"open", "opens", "pull", "pulls", "slide"})
DETERMINERS = frozenset({"the", "a", "an", "this", "that", "these", "those", "my", "your", "its", "their",
                         "some", "any", "our"})
PRONOUNS = frozenset({"it", "them", "him", "her", "they", "i", "you", "me", "we", "us", "yourself"})
CONJUNCTIONS = frozenset({"and", "so", "after", "before", "while", "once", "when", ",", "but", "or"})
# Multi-word prepositions joined to one token (longest first) before single words are looked up.
JOINED = (
    "into the inside of", "onto the top of", "on the top of", "to the top of", "on top of", "to top of",
    "inside of", "out of", "off of", "in to", "on to", "next to", "close to", "without touching",
    "without hitting", "without bumping into", "without knocking", "on top", "in between",
)
PLACE_PREPS = frozenset({
    "in", "into", "on", "onto", "inside", "to", "atop", "within", "on_top_of", "inside_of", "in_to", "on_to",
    "into_the_inside_of", "on_the_top_of", "onto_the_top_of", "to_the_top_of", "to_top_of", "towards",
    "toward", "at", "on_top", "next_to", "close_to", "above", "over_to",
})
SOURCE_PREPS = frozenset({"from", "off", "out_of", "off_of", "with"})
# A phrase after these is passed or avoided on the way (wall_avoidance's walls): by kind alone.
ROUTE_PREPS = frozenset({
    "through", "between", "past", "around", "via", "across", "avoiding", "avoid", "without", "along",
    "beyond", "behind", "without_touching", "without_hitting", "without_bumping_into", "without_knocking",
    "in_between", "under", "below", "beside", "near", "by",
})
# Words that are no object of the task: the robot itself, the way it goes, what it builds, counts
# and ordinals; "other" in "the other cube" only says it is not the first one.
IGNORED = frozenset({
    "robot", "gripper", "hand", "arm", "claw", "end", "effector", "end-effector", "tool", "tcp",
    "gap", "gaps", "opening", "openings", "hole", "holes", "way", "path", "route", "tower", "pile",
    "table", "tabletop", "floor", "two", "three", "both", "all", "each", "every", "either", "other",
    "another", "second", "third", "same", "remaining", "last", "one's", "there", "here", "top", "side",
    "instead", "too", "again", "carefully", "please", "not", "do", "don't", "dont",
})
# Nouns for "whatever is to be moved": a slot of one category takes them, one of several cannot.
OBJECT_NOUNS = frozenset({"object", "thing", "item", "stuff", "something", "objects", "things", "items"})
# Nouns that say where something goes but not what it is: they give a place slot's default prompt.
ROLE_NOUNS = frozenset({
    "target", "goal", "destination", "marker", "spot", "location", "position", "container", "receptacle",
    "mark", "endpoint", "finish", "place", "area", "zone",
})
PRONOUN_HEADS = frozenset({"one", "ones"})
# Size words name slots such as cup_stacking's small_cup and large_cup.
SIZE_SYNONYMS = {
    "small": "small", "smaller": "small", "smallest": "small", "little": "small", "tiny": "small",
    "large": "large", "larger": "large", "largest": "large", "big": "large", "bigger": "large",
    "biggest": "large", "wide": "large", "wider": "large",
}
COLOUR_EXTRAS = frozenset({"dark", "light", "pink", "beige", "silver", "gold", "tan", "magenta", "navy",
                           "lime", "sky", "violet", "cyan", "teal", "black", "gray"})

# Nouns per category beyond the vocabulary's phrasings. Categories may share a noun ("box" is a
# container and a carton, "block" a cube and a cuboid): a task's own slots decide which it is.
EXTRA_NOUNS: dict[str, tuple[str, ...]] = {
    "ball": ("marble", "orb", "globe"),
    "box": ("basket", "bin", "tray", "crate", "case"),
    "cup": ("mug", "glass", "tumbler", "beaker", "teacup"),
    "paper": ("sheet", "card", "page", "note", "mat", "napkin", "sheet of paper", "piece of paper"),
    "bowl": ("dish", "basin", "pot"),
    "cube": ("block", "die", "dice", "brick"),
    "cylinder": ("can", "tin", "tube", "canister", "cylinder", "soda can", "tin can"),
    "carton": ("box", "carton", "package", "parcel", "packet", "crate", "cuboid", "block", "brick"),
    "cabinet": ("drawer", "cabinet", "cupboard", "chest of drawers", "dresser", "cabinet drawer"),
    "platform": ("platform", "stand", "pedestal", "plinth", "ledge", "shelf", "step", "riser", "incline",
                 "ramp", "podium"),
    "wall": ("wall", "barrier", "partition", "fence", "divider", "obstacle"),
    "goal": ("goal", "disc", "disk", "circle", "pad", "dot", "marker", "goal marker", "goal disc"),
    "bread": ("bread", "loaf", "toast"),
    "fruit": ("banana", "apple", "orange fruit", "pear", "lemon", "fruit"),
    "utensil": ("spoon", "fork", "knife", "spatula", "pen", "pencil", "scissors"),
    "bottle": ("bottle", "jar", "flask", "vase"),
}
