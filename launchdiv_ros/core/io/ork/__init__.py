"""The parts of the OpenRocket reader (core/io/openrocket.py is its public face): the file
(:mod:`.archive`), the component tree and its positions (:mod:`.tree`), the outer airframe
and the fins (:mod:`.outline`), the masses and their overrides (:mod:`.masses`)."""
