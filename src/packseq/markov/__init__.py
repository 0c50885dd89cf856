"""The thesis's model: Apriori-style pair mining, the first-order Markov chain, its decoders (Algorithm 4.1)
and the thesis's own pickled model file."""

from packseq.markov.chain import MarkovChain

__all__ = ["MarkovChain"]
