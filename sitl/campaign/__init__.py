"""Monte Carlo campaigns: N seeded in-process runs of one scenario over perturbed plants, on a
process pool or a Dask cluster (`reefglider-campaign`; docs/campaigns.md)."""
