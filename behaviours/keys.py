"""Blackboard keys of the fetch tree, in one place (py_trees namespaces, absolute names).

Only the data-gathering branch writes the raw sensor keys; every other behaviour lists the keys
it reads [r] and writes [w] in its docstring.
"""

from __future__ import annotations

# Sensors (written by the data-gathering branch only).
CAMERA = "/sensors/camera"            # Frame | None: the frame rendered on this tick
CAMERA_REQUEST = "/sensors/camera_request"  # float | None: zoom wanted on the next tick
SCAN = "/sensors/scan"                # LaserScan
ODOMETRY = "/sensors/odometry"        # Odometry
TIME_S = "/sensors/time_s"            # simulated time of this tick
FAULT = "/sensors/fault"              # str | None: what is wrong with the sensors now
FAULT_SINCE_S = "/sensors/fault_since_s"  # float | None: simulated time it began

# Localisation.
POSE = "/localisation/pose"           # (3,) map-frame x, y, yaw
COVARIANCE = "/localisation/covariance"  # (3, 3)

# Mission.
UTTERANCE = "/mission/utterance"      # Path | None: the WAV to transcribe
TEXT = "/mission/text"                # str: what was said
ROOM = "/mission/room"                # str: canonical room name
DESCRIPTION = "/mission/description"  # str: the object as described
KIND = "/mission/kind"                # str: apple | orange | banana
PERSON = "/mission/person"            # (x, y) | None: where to bring it (map frame)

# Imagination.
IMAGINATION_JOB = "/imagination/job"  # Future of (images, reference): StartImagine's drawing
IMAGES = "/imagination/images"        # list of (64, 64, 3) uint8
COLOURS = "/imagination/colours"      # list[Colour]: dominant colours over the images
REFERENCE = "/imagination/reference"  # perception.matcher.Imagined: what boxes are scored against

# Navigation.
GOAL_DESIRED = "/navigation/goal_desired"    # (x, y): the room's stored coordinate
GOAL_ADJUSTED = "/navigation/goal_adjusted"  # (x, y): the sampled, reachable goal
PATH = "/navigation/path"                    # (M, 2) map-frame points | None

# Search.
CANDIDATES = "/search/candidates"     # list[Candidate]: this frame's scored boxes
MATCH = "/search/match"               # perception.matcher.Match | None: the accepted match
ROTATIONS = "/search/rotations"       # int: rotations done so far
REJECTED = "/search/rejected"         # list[(x, y)]: map points of matches the approach lost
SIGHTING = "/search/sighting"         # (x, y) | None: a turn's best box, not seen again
LEAD = "/search/lead"                 # (x, y) | None: an object seen beyond an obstacle (InReach)
PLACES = "/search/places"             # list[SearchPlace]: where the search turns next, in order
PLACE = "/search/place"               # SearchPlace | None: where it turns now

# Approach.
TRACK = "/approach/track"             # behaviours.track.FollowedObject | None: the tracked object
DETOUR = "/approach/detour"           # navigation.detour.DetourPlan | None: the way round
STOP = "/approach/stop"               # behaviours.approach.Stop | None: where and why it stopped
SUPPORT = "/approach/support"         # perception.support.OnSupport | None: the table it stands on
REACH = "/approach/reach"             # navigation.reach.ReachPose | None: the side to reach it from

# The arm.
GRASP = "/arm/grasp"                  # perception.locate.GraspPoint | None: where to pick it
HOLD = "/arm/hold"                    # behaviours.arm.Hold | None: where the cup sealed on it

# Outcome.
OUTCOME = "/outcome"                  # Outcome | None

# Services, loaded once per process.
IMAGINE = "/services/imagine"
SIMILARITY = "/services/similarity"
CLASSIFIER = "/services/classifier"  # perception.fruit_classifier.FruitClassifier (closed set)
PLANNER = "/services/planner"
LOCALISER = "/services/localiser"
TRANSCRIBER = "/services/transcriber"
