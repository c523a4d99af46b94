"""Non-learned path planners, run through the same export and simulator as learned plans."""

from paintnet.planners.raster import RasterConfig, RasterPlan, plan_raster, plan_raster_detailed

__all__ = ["RasterConfig", "RasterPlan", "plan_raster", "plan_raster_detailed"]
