"""Live viewers of a policy (``play.py --viewer``): the shared simulation loop (:mod:`.session`), the browser viewer
on viser (:mod:`.browser`, ``pip install -e ".[viewer]"``) and MuJoCo's desktop viewer (:mod:`.native`). May import
every other layer; none imports it."""
