"""What a verifier is asked: :class:`~.query.Query` and its region tests (:mod:`.query`), the
band helpers (:mod:`.band`), the barrier conditions (a)-(d) and their builders
(:mod:`.barrier`), and the conditions of a certificate file (:mod:`.from_certificate`).

This layer sits below ``verifiers``, ``export`` and ``synth`` and imports only from
``template``, ``system``, ``model``, ``certificate``, ``errors`` and the libraries.
"""
