"""The SPARQL 1.1 Protocol's web side: the request parser (``request``), the Protocol dataset
(``dataset``), content negotiation and the result serialisers (``results``), and the guards on
researcher queries (``guards``). Evaluating a query is the sparql service's (``app.services.sparql``)."""
