"""SPARQL 1.1 Protocol helpers: request parsing, dataset handling, result serialisation, guards."""
