// The NIfTI-1/NIfTI-2 and Analyze reader: nibabel-written files (sform, scaling, byte order,
// pairs) and nibabel's own test data.
#include <splinevdb/grid/GridFromDense.h>
#include <splinevdb/read/MedicalReaders.h>
#include <splinevdb/read/VolumeReader.h>
#include <splinevdb/sample/Sampler.h>
#include <splinevdb/util/Error.h>
#include <splinevdb/io/VdbFile.h>

#include "TestSupport.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <filesystem>
#include <functional>
#include <random>
#include <sstream>
#include <vector>

using namespace splinevdb;

#include "ReaderTestSupport.h"

using namespace readertest;

// ----------------------------------------------------------------- NIfTI (nibabel)

TEST(Nifti, NibabelFilesSformScalingEndiannessNifti2AndPairs)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,nibabel");
    const std::string dir = testsupport::tempDir("nifti_nib");
    std::ostringstream s;
    s << "import numpy as np, nibabel as nib\n"
         "i,j,k=np.meshgrid(np.arange(5),np.arange(4),np.arange(3),indexing='ij')\n"
         "a=(i+10*j+100*k-20).astype('>i2')\n"
         "sf=np.array([[0,-2,0,10],[1.5,0,0,20],[0,0,3,30],[0,0,0,1.]])\n"
         "qf=np.diag([7.,7,7,1])\n"
         "for name,cls,dt in [('be.nii',nib.Nifti1Image,'>i2'),('le.nii.gz',nib.Nifti1Image,'<i2'),"
         "('n2.nii',nib.Nifti2Image,'<i2'),('pair.img',nib.Nifti1Pair,'>i2')]:\n"
         "  img=cls(a.astype(dt),sf)\n"
         "  img.set_qform(qf,code=1); img.set_sform(sf,code=2)\n"
         "  img.header.set_slope_inter(0.5,3)\n"
         "  img.header.set_xyzt_units('mm')\n"
         "  nib.save(img,'"
      << dir
      << "/'+name)\n"
         "q=nib.Nifti1Image(a.astype('<f4'),None); q.set_qform(np.diag([2.,3,4,1]),code=1); "
         "q.set_sform(None,code=0)\n"
         "q.header.set_slope_inter(1,0); nib.save(q,'"
      << dir
      << "/qonly.nii')\n"
         "t=nib.Nifti1Image(np.stack([a,a+1000],axis=3).astype('<i2'),sf); "
         "t.header.set_slope_inter(1,0); nib.save(t,'"
      << dir << "/t.nii')\n";
    writeFile(dir + "/make.py", s.str());
    auto r = testsupport::run(py + " " + dir + "/make.py");
    ASSERT_EQ(r.exitCode, 0) << r.err;

    for (const std::string f : {"be.nii", "le.nii.gz", "n2.nii", "pair.img", "pair.hdr"}) {
        SCOPED_TRACE(f);
        ReadOptions o;
        o.world = WorldConvention::File;
        DenseVolume v = readVolume(dir + "/" + f, o);
        expectRamp(v, 0.5, 3.0);
        EXPECT_EQ(v.rescaleSlope, 0.5);
        EXPECT_EQ(v.rescaleIntercept, 3.0);
        EXPECT_EQ(v.sourceFormat, f == "n2.nii" ? "nifti2" : "nifti1");
        EXPECT_EQ(v.space, "RAS");
        EXPECT_EQ(v.units, "mm");
        // sform wins over the (different) qform
        expectVec(makeTransform(v.geometry)->indexToWorld(openvdb::Vec3d(1, 1, 1)), {8, 21.5, 33});
        o.world = WorldConvention::Lps;
        v = readVolume(dir + "/" + f, o);
        expectVec(makeTransform(v.geometry)->indexToWorld(openvdb::Vec3d(1, 1, 1)),
                  {-8, -21.5, 33});
    }
    DenseVolume q = readVolume(dir + "/qonly.nii", {});
    expectRamp(q);
    expectVec(q.geometry.spacing, {2, 3, 4});

    const std::string msg = expectError([&] { readVolume(dir + "/t.nii", {}); });
    EXPECT_NE(msg.find("--frame"), std::string::npos) << msg;
    ReadOptions o;
    o.select.frame = 1;
    expectRamp(readVolume(dir + "/t.nii", o), 1.0, 1000.0);

    // truncated
    std::string bytes = testsupport::readFile(dir + "/be.nii");
    writeFile(dir + "/cut.nii", bytes.substr(0, bytes.size() - 20));
    const std::string cut = expectError([&] { readVolume(dir + "/cut.nii", {}); });
    EXPECT_NE(cut.find("cut.nii"), std::string::npos) << cut;
    writeFile(dir + "/garbage.nii", std::string(400, 'x'));
    EXPECT_NE(expectError([&] { readVolume(dir + "/garbage.nii", {}); }).find("garbage.nii"),
              std::string::npos);
}

TEST(Nifti, NibabelTestDataBigEndianNifti2And4D)
{
    SPLINEVDB_REQUIRE_PYTHON(py, "numpy,nibabel");
    const std::string dir = testsupport::tempDir("nifti_nibdata");
    std::ostringstream s;
    s << "import nibabel as nib, numpy as np, os\n"
         "d=os.path.join(os.path.dirname(nib.__file__),'tests','data')\n"
         "for f,fr in "
         "[('anatomical.nii',None),('example4d.nii.gz',1),('example_nifti2.nii.gz',1)]:\n"
         "  i=nib.load(os.path.join(d,f)); a=np.asanyarray(i.dataobj).astype('f4')\n"
         "  if fr is not None: a=a[...,fr]\n"
         "  open('"
      << dir
      << "/'+f+'.ref','wb').write(a.flatten(order='F').tobytes())\n"
         "  w=i.affine@np.array([1,2,3,1.])\n"
         "  open('"
      << dir
      << "/'+f+'.txt','w').write('%s\\n%.12g %.12g %.12g\\n' % "
         "(os.path.join(d,f),w[0],w[1],w[2]))\n";
    writeFile(dir + "/make.py", s.str());
    auto r = testsupport::run(py + " " + dir + "/make.py");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    for (const std::string f : {"anatomical.nii", "example4d.nii.gz", "example_nifti2.nii.gz"}) {
        SCOPED_TRACE(f);
        std::istringstream txt(testsupport::readFile(dir + "/" + f + ".txt"));
        std::string path;
        openvdb::Vec3d w;
        txt >> path >> w[0] >> w[1] >> w[2];
        ReadOptions o;
        o.world = WorldConvention::File;
        if (f != "anatomical.nii") {
            EXPECT_NE(expectError([&] { readVolume(path, o); }).find("--frame"), std::string::npos);
            o.select.frame = 1;
        }
        DenseVolume v = readVolume(path, o);
        const std::string ref = testsupport::readFile(dir + "/" + f + ".ref");
        ASSERT_EQ(ref.size(), v.values.size() * 4);
        EXPECT_EQ(std::memcmp(ref.data(), v.values.data(), ref.size()), 0);
        expectVec(makeTransform(v.geometry)->indexToWorld(openvdb::Vec3d(1, 2, 3)), w, 1e-4);
        EXPECT_EQ(v.sourceFormat, f == "example_nifti2.nii.gz" ? "nifti2" : "nifti1");
    }
}
