// The image plugin's entry point (compiled into libsplinevdb_image.so, or into the library itself
// in a static build).
#include "ImagePlugin.h"

extern "C" const splinevdb::detail::ImagePlugin* splinevdb_image_plugin()
{
    using namespace splinevdb::detail;
    static const ImagePlugin plugin{kImagePluginAbi, &oiioWriteImage, &oiioReadImageChannels,
                                    &oiioReadImageRGBA, &oiioReadTiffSlices};
    return &plugin;
}
